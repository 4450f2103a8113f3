"""The training entry point, `parl-train` and `python -m parl.main` alike (`main`; Hydra's task
function is `hydra_main`): parl-train action=apf seed=0,1,2 -m

A run dir that already holds a checkpoint is continued when it belongs to the same config (this
is how a rerun multirun with a fixed hydra.sweep.dir resumes its unfinished jobs), skipped when
its summary.json says it finished, and refused (exit 2, naming the differing fields) when its
config differs. config.yaml is written only after that check. `resume=<dir>` continues a run dir
with the config stored in its checkpoint (parl.training.resume: a differing config.yaml or
override is refused unless resume_allow lists the field); it runs in that dir, and a finished run
with nothing changed says so in one line. An invalid config, a `resume=` that cannot continue and
a flag that unpickles a file exit 2 before Hydra creates any dir; SIGTERM/SIGUSR2 stop a whole
sweep (parl.training.sweep_stop), which then exits 143 (SIGTERM).
"""
from __future__ import annotations

import json
import re
import signal
import sys
from pathlib import Path

import traceback

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from parl.code_trust import trust_config
from parl.paths import CONF_DIR
from parl.training import resume, sweep_stop
from parl.training.disk import DiskWriteError, check_writable, describe, is_disk_error
from parl.training.resume import NON_IDENTITY, record_changes  # noqa: F401 - NON_IDENTITY re-exported
from parl.training.run_lock import RunDirBusy, RunDirLock



def job_dir_name(override_dirname: str) -> str:
    """Sweep subdir of a job from Hydra's override_dirname (`action=apf,seed=0`): path separators
    replaced, booleans lower-cased (the joblib launcher writes `True` where the basic one writes
    `true`: a sweep rerun with the other launcher must find the same dirs), `default` for a job
    without overrides."""
    name = re.sub(r"[/\\\x00]", "_", str(override_dirname)).strip()
    name = re.sub(r"(?<==)(True|False)(?=,|$)", lambda m: m.group(1).lower(), name)
    return "default" if name in ("", ".", "..") else name   # one component below the sweep dir


if not OmegaConf.has_resolver("parl_job_dir"):
    OmegaConf.register_new_resolver("parl_job_dir", job_dir_name)
if not OmegaConf.has_resolver("parl_fields_help"):   # --help's field list, from the dataclasses that declare the fields
    OmegaConf.register_new_resolver("parl_fields_help", lambda: __import__("parl.config_schema").config_schema.fields_help())


def stored_config(run_dir: Path, which: str = "last") -> dict | None:
    """The config of the checkpoint in run_dir (None if there is none): the checkpoint's own
    (parl.training.checkpoint.load_resume_checkpoint: weights_only; checkpoint.prev.pt only when
    `which` is "previous"), upgraded to today's fields. CheckpointError when it does not read."""
    got = _resume_checkpoint(run_dir, which)
    return None if got is None else got[2]


def _resume_checkpoint(run_dir: Path, which: str = "last"):
    """(checkpoint, its file, its config as a plain dict) or None."""
    from parl.config import upgrade_config
    from parl.training.checkpoint import load_resume_checkpoint
    got = load_resume_checkpoint(run_dir, which, warn=lambda m: print(f"parl: warning: {m}", file=sys.stderr))
    if got is None:
        return None
    ck, path = got
    return ck, path, OmegaConf.to_container(upgrade_config(OmegaConf.create(ck["config"])), resolve=True)


def finished_summary(run_dir: Path) -> dict | None:
    """summary.json when it says the run finished; None when it is absent, garbled or unfinished
    (the run is then continued from its checkpoint, which rewrites it)."""
    try:
        s = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    return s if isinstance(s, dict) and s.get("finished") is True else None


def resume_override(run_dir) -> str:
    """`resume=<dir>` as one shell word Hydra parses (sweep subdirs hold '=' and ',')."""
    d = str(run_dir)
    return f"resume={d}" if re.fullmatch(r"[\w./+-]+", d) else f"\"resume='{d}'\""


def _fail(msg: str, what: str = "invalid config"):
    _discard_new_run_dir()
    print(f"parl: {what}: {msg}", file=sys.stderr)
    sys.exit(2)


# What Hydra writes into a job's dir before the job function runs (hydra.output_subdir).
_HYDRA_FILES = {"config.yaml", "hydra.yaml", "overrides.yaml"}


def _discard_new_run_dir() -> None:
    """Remove the job dir Hydra just created when it holds nothing but Hydra's own .hydra/ files:
    a job refused before it wrote anything leaves no dir behind. A dir with anything else in it
    (a run's files) is left as it is; outside a Hydra job this does nothing."""
    try:
        hc = HydraConfig.get()
    except ValueError:   # not inside a Hydra job (the entry's own checks)
        return
    d, sub = Path(hc.runtime.output_dir), hc.output_subdir
    if sub is None or not d.is_dir():
        return
    inside = list(d.iterdir())
    h = d / str(sub)
    if [p.name for p in inside] != [h.name] or not h.is_dir() or not {p.name for p in h.iterdir()} <= _HYDRA_FILES:
        return
    for f in h.iterdir():
        f.unlink()
    h.rmdir()
    d.rmdir()


def resume_refusal(value) -> str | None:
    """Why `resume=<value>` cannot continue (one line), None when it names a run dir with a
    checkpoint.pt. Checked before Hydra starts, so a refused resume creates no dir."""
    if isinstance(value, (list, dict)) or OmegaConf.is_config(value):
        return f"resume={value!r}: expected the path of one run directory"
    d = Path(str(value))
    if not d.is_dir():
        return f"resume={str(value)!r}: no such run directory"
    if not (d / "checkpoint.pt").is_file():
        return (f"resume={str(value)!r}: {d} holds no checkpoint.pt (not a run directory, or its run stopped "
                "before its first checkpoint: start it afresh)")
    return None


def _hydra_word(key: str, value: str) -> str:
    """`key=value` as one override Hydra parses (paths of sweep jobs hold '=' and ',')."""
    return f"{key}={value}" if re.fullmatch(r"[\w./+-]+", value) else f"{key}='{value}'"


def resume_arguments(args: list[str]) -> list[str]:
    """The command line with `resume=<dir>` checked (resume_refusal; exit 2) and Hydra pointed at
    that dir: hydra.run.dir=<dir> and hydra.output_subdir=null, so Hydra neither creates a new run
    dir (it named one after the default action: `..._apf_s0` for a VICES run) nor rewrites the
    run's .hydra/. A `hydra.run.dir` given beside resume= is dropped: the run continues where it
    is. Unchanged without resume=."""
    words = [a for a in args if not a.startswith("-")]
    try:
        parsed = OverridesParser.create().parse_overrides(words)
    except Exception:   # noqa: BLE001 - Hydra reports a command line it cannot parse itself
        return args
    res = [o for o in parsed if o.key_or_group == "resume" and not o.is_delete()]
    if not res or res[-1].value() is None:
        return args
    o = res[-1]
    if o.is_sweep_override() or "-m" in args or "--multirun" in args:
        _fail("resume= continues one run dir, not a sweep: to continue a sweep, rerun its command with the same "
              "hydra.sweep.dir (each unfinished job continues)", "cannot continue")
    why = resume_refusal(o.value())
    if why is not None:
        _fail(why, "cannot continue")
    keep = [a for a in args if a.split("=", 1)[0].lstrip("+") not in ("hydra.run.dir", "hydra.output_subdir")]
    return [*keep, _hydra_word("hydra.run.dir", str(o.value())), "hydra.output_subdir=null"]


def output_target(args) -> str:
    """The part of the run dir (hydra.run.dir, or hydra.sweep.dir with -m) fixed before Hydra
    resolves it: the command line's value or conf/config.yaml's, up to its first interpolation
    (outputs/runs/ for the default); what parl.training.disk.check_writable inspects."""
    key = "hydra.sweep.dir" if ("-m" in args or "--multirun" in args) else "hydra.run.dir"
    given = [a.split("=", 1)[1] for a in args if a.lstrip("+").split("=", 1)[0] == key and "=" in a]
    if given:
        value = given[-1].strip("'\"")
    else:
        node = OmegaConf.to_container(OmegaConf.load(Path(CONF_DIR) / "config.yaml"), resolve=False)
        for part in key.split("."):
            node = node.get(part, {}) if isinstance(node, dict) else {}
        value = node if isinstance(node, str) else "."
    return value.split("${")[0] or "."


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def hydra_main(cfg: DictConfig) -> float:
    """Hydra's task function: one job. Reached through `main` (the command line checked first);
    launchers that run jobs elsewhere (joblib, submitit) pickle it by this name."""
    from parl.config import ConfigError, validated
    trust_config(cfg)      # the user's own composition (a stored config's code names are checked against it)
    sweep_stop.install()   # a joblib worker: its first job puts the sweep's handler in place
    run_dir = Path(cfg.resume) if cfg.resume is not None else Path(HydraConfig.get().runtime.output_dir)
    why = sweep_stop.stopped()
    if why is not None:
        print(f"parl: the sweep was stopped ({why}); {run_dir} not started (rerun the same command to continue)",
              file=sys.stderr)
        return float("nan")
    typed = None
    if cfg.resume is None:
        try:
            typed = validated(cfg)   # the entry point's check of this job's tree, when it ran in this process
        except ConfigError as e:
            _fail(str(e))   # removes the dir Hydra just made
    else:
        why = resume_refusal(cfg.resume)   # `main` checked it already; a launcher's job checks again
        if why is not None:
            _fail(why, "cannot continue")
    try:
        with RunDirLock(run_dir):
            return _run(cfg, run_dir, typed)
    except RunDirBusy as e:
        # In a multirun the other jobs go on; nan: this job produced no result of its own.
        print(f"parl: {e}; skipped", file=sys.stderr)
        return float("nan")
    except Exception as e:
        if is_disk_error(e):   # the disk, not parl: one line naming the file and the file system, exit 1
            what = e if isinstance(e, DiskWriteError) else describe(e, getattr(e, "filename", None) or run_dir)
            print(f"parl: the run stopped: {what}; the run's files up to "
                  f"its last checkpoint are intact: free space (or fix {run_dir}) and rerun the same command to "
                  "continue", file=sys.stderr)
            sys.exit(1)
        _report_failed_job(run_dir)
        raise


def _report_failed_job(run_dir: Path) -> None:
    """A multirun job's exception, printed when it happens: Hydra keeps a failed job's exception in
    its result and raises it only after every job of the batch has run (hours later in a sweep)."""
    if HydraConfig.get().mode == RunMode.MULTIRUN:
        print(f"parl: {run_dir}: the job failed (the sweep goes on; Hydra reports the error when it ends):\n"
              + traceback.format_exc(), file=sys.stderr, flush=True)


def _continued_config(cfg: DictConfig, run_dir: Path, typed=None):
    """(the config to train with, its RunConfig, the checkpoint to continue or None, the config
    changes applied): the run dir's checkpoint config is the truth (parl.training.resume). `typed`:
    cfg's RunConfig when the job validated it (a fresh job). Exits 2 with one line when the
    checkpoint does not read, a field differs that resume_allow does not list, the config is
    invalid, or the CSVs hold fewer rows than the checkpoint counts."""
    from parl.config import ConfigError, run_config, upgrade_config
    from parl.training.checkpoint import CheckpointError
    from parl.training.loop import check_resume_rows
    allow = list(cfg.get("resume_allow", None) or [])
    try:
        got = _resume_checkpoint(run_dir, str(cfg.get("resume_checkpoint", "last")))
        if got is None:
            return cfg, typed if typed is not None else run_config(cfg), None, {}
        ck, path, stored = got
        if cfg.resume is not None:
            try:
                on_disk = OmegaConf.to_container(upgrade_config(OmegaConf.load(run_dir / "config.yaml")), resolve=True)
            except FileNotFoundError:
                on_disk = None
            except Exception as e:   # noqa: BLE001 - a garbled config.yaml: the checkpoint's config rewrites it
                print(f"parl: warning: {run_dir / 'config.yaml'} does not read ({type(e).__name__}); continuing with "
                      "the config stored in the checkpoint", file=sys.stderr)
                on_disk = None
            overrides = HydraConfig.get().overrides.task
            new, changes = resume.resume_config(stored, on_disk, resume.command_line_fields(cfg, overrides), allow)
            new["resume"], new["resume_allow"] = str(run_dir), allow
            out = upgrade_config(OmegaConf.create(new))
        else:
            _, changes = resume.merge_allowed(stored, OmegaConf.to_container(cfg, resolve=True), allow)
            out = cfg
        # a stored config: the fields an older parl lacked take the values it ran with
        rc = typed if out is cfg and typed is not None else run_config(out)
        check_resume_rows(run_dir, ck["counters"])
    except resume.ResumeRefused as e:
        _fail(f"{run_dir} holds a checkpoint of a different config; differing fields: {e}. Use another run dir "
              f"(hydra.run.dir / hydra.sweep.dir), {resume_override(run_dir)} alone to continue it with its own config, "
              "or resume_allow=[field,...] to apply the listed changes (recorded in config_changes.jsonl)", "cannot continue")
    except ConfigError as e:
        _fail(str(e))
    except CheckpointError as e:
        _fail(str(e), "cannot continue")
    return out, rc, (ck, path), changes


def _percent(rate) -> str:
    """An evaluation's success rate as the progress bar shows it (81.5 %); 'none' before any."""
    return "none" if rate is None else f"{100 * float(rate):.1f} %"


def _run(cfg: DictConfig, run_dir: Path, typed=None) -> float:
    """Check the run dir against the config (skip a finished run, continue an unfinished one of the
    same config, refuse another config's), then train the RunConfig; under the run dir's lock."""
    cfg, typed, resume_from, changes = _continued_config(cfg, run_dir, typed)
    if cfg.resume is not None and not changes:
        done = finished_summary(run_dir)
        if done is not None:   # nothing to do: no plan, nothing written
            print(f"parl: {run_dir}: already finished ({done.get('decisions')} decisions, {done.get('physics_steps')} "
                  "physics steps, summary.json); nothing to continue", file=sys.stderr)
            return float(done.get("last_eval_success") or 0.0)
    if resume_from is not None and cfg.resume is None:
        done = finished_summary(run_dir)
        if done is not None:
            print(f"parl: {run_dir}: finished already ({done.get('decisions')} decisions, {done.get('physics_steps')} "
                  "physics steps, summary.json); skipped", file=sys.stderr)
            return float(done.get("last_eval_success") or 0.0)
        print(f"parl: {run_dir}: continuing the same config from its {resume_from[1].name}", file=sys.stderr)
    if changes:
        c = resume_from[0]["counters"]
        record_changes(run_dir, changes, {"physics_step": c.get("physics"), "decision_step": c.get("decisions")})
        print(f"parl: {run_dir}: continuing with changed fields (resume_allow): "
              + "; ".join(f"{k}: {o!r} -> {n!r}" for k, (o, n) in changes.items()), file=sys.stderr)
    from parl.training.loop import train
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    summary = train(typed, run_dir, resume_from=resume_from)
    if summary["interrupted"]:
        print(f"parl: interrupted ({summary['signal']}); checkpoint saved. Continue with: python -m parl.main "
              f"{resume_override(run_dir)}  (or rerun the same command: an unfinished run dir of the same config "
              "is continued)", file=sys.stderr)
        if summary["signal"] in ("SIGTERM", "SIGUSR2"):
            # Pass the signal on to the handler that was there before: parl.training.sweep_stop's
            # (no new job of the sweep starts), which calls submitit's requeue handler under
            # hydra-submitit-launcher (it requeues the job and exits).
            signum = getattr(signal, summary["signal"])
            h = signal.getsignal(signum)
            if callable(h):
                h(signum, None)
    else:
        print(f"parl: done: {summary['decisions']} decisions, {summary['physics_steps']} physics steps, "
              f"{summary['updates']} gradient steps, {summary['episodes']} episodes, {summary['wall_time_s']} s; "
              f"last eval success {_percent(summary['last_eval_success'])}; outputs in {run_dir}")
    return float(summary["last_eval_success"] or 0.0)


def main() -> None:
    """`parl-train` and `python -m parl.main`, one entry: the command line refused in one line
    (exit 2) before Hydra creates any dir when it names a flag that unpickles a file
    (parl.config.refused_flag), a `resume=` that cannot continue (resume_arguments) or a config
    that does not validate, every job of a sweep included (parl.config.check_command_line); then
    the sweep-stop handler (parl.training.sweep_stop) and Hydra. A sweep stopped by SIGTERM/SIGUSR2
    exits 128 + the signal (143)."""
    from parl.config import NO_RUN_FLAGS, check_command_line, refused_flag
    args = sys.argv[1:]
    msg = refused_flag(args)
    if msg is not None:
        _fail(msg, "refused")
    args = resume_arguments(args)
    msg = check_command_line(args)
    if msg is not None:
        _fail(msg)
    if not any(a.split("=")[0] in NO_RUN_FLAGS for a in args):
        msg = check_writable(output_target(args))
        if msg is not None:
            _fail(msg, "cannot write the run")
    sys.argv[1:] = args
    sweep_stop.install()
    try:
        hydra_main()
    finally:
        why = sweep_stop.cleanup()
        if why is not None and ("-m" in sys.argv or "--multirun" in sys.argv):
            print(f"parl: the sweep was stopped ({why}): the running jobs checkpointed, no new job started; "
                  "rerun the same command to continue every job", file=sys.stderr)
            # a stopped sweep is not a finished one: exit as a shell reports a signal (143 for
            # SIGTERM), so a script chaining sweeps under `set -e` stops too
            sys.exit(128 + int(getattr(signal, why, signal.SIGTERM)))


if __name__ == "__main__":
    main()
