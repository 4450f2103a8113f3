"""The training loop: Collector -> replay buffer -> learner updates, periodic grid evaluation,
checkpoints, CSV rows. Budget and evaluation period are counted in `budget.unit`: policy
decisions (the text's environment steps) or 1 kHz physics steps (equal simulated time); the run
stops at the first batch boundary at or past `budget.amount`, so it overshoots by less than one
batch (algo.frames_per_batch decisions). train.csv and eval.csv carry both counters and the
gradient steps made so far.

`train` reads as its stages: envs, learner (algo.name / algo.cls, parl.agents.learner), replay
buffer, run state (fresh or from checkpoint.pt), CSV writers and logger, collector; then the
loop of `Training.run` (collect a batch, write its episodes, extend the buffer, update, evaluate
or checkpoint). The named blocks are timed by the `timer` passed in (parl.training.timing).

Checkpoints (checkpoint.pt, atomic) are of three kinds, all at batch boundaries:
- "eval": right after each evaluation; the training env is then reset, in the uninterrupted run
  as in a resumed one. With the RNG states restored, a run resumed from such a checkpoint
  regenerates exactly the rows an uninterrupted run writes (train.csv's wall_time column aside).
  This holds for algo.num_envs == 1 only.
- "interval": every `checkpoint_every_s` wall-clock seconds. It does not reset the env, so it
  leaves the uninterrupted run's trajectory untouched (same-seed runs stay identical whatever
  the wall clock does); a run resumed from it starts a new episode (the one in progress is cut),
  so from there on it is a valid continuation but not bit-identical to the uninterrupted run.
- "signal": SIGINT, SIGTERM or SIGUSR2 (parl.training.stop) set a flag; the loop checkpoints at
  the next batch boundary and returns (interrupted). Resume as from an "interval" checkpoint.
In every case no row is lost or duplicated: on resume the CSVs are cut back to the row counts
stored in the checkpoint; a CSV with fewer rows than those is refused (continuing it would leave
a gap). Each checkpoint.pt write keeps the one before as checkpoint.prev.pt: a resume whose
checkpoint.pt does not read stops with the reason, and continues from checkpoint.prev.pt only when
asked to (resume_checkpoint=previous; parl.training.checkpoint.load_resume_checkpoint).

Multi-core collection (algo.num_envs > 1): the Collector drives a ParallelEnv (one worker process
per env) or a SerialEnv (algo.collector_backend) of make_env, worker i seeded with seed + i. Its
batches are [num_envs, F / num_envs]; they are flattened time-major (step 0 of env 0, 1, ..., then
step 1 ...), so train.csv rows are ordered by collection step, then env index, and the cumulated
physics_step of a row counts every env's steps up to that point. The simulators' RNGs live in the
workers and are not checkpointed: a resumed run continues correctly but not bit-exactly.
Evaluation always uses one separate env.
"""
from __future__ import annotations

import functools
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs import ParallelEnv, SerialEnv
from tqdm import tqdm

from parl.agents.cpu_bf16 import bf16_warning
from parl.agents.learner import build_learner, resolve_device
from parl.config import RunConfig, min_decisions, typed, updates_per_batch, warmup_decisions
from parl.envs.factory import make_env
from parl.rollout.grid import evaluate, pack_trajectories
from parl.evaluation.registry import aggregate
from parl.evaluation.registry import use as use_metrics
from parl.evaluation.registry import logged as logged_metrics
from parl.evaluation.selection import checkpoint_score, is_better
from parl.provenance import versions
from parl.training.checkpoint import CheckpointError, load_resume_checkpoint, save_atomic, set_aside_skipped_checkpoint
from parl.training import console
from parl.training.console import progress_bar_options, quiet_torchrl
from parl.training.csv_rows import RowWriter, count_rows, truncate_rows
from parl.training.disk import write_atomic
from parl.training.loggers import make_logger
from parl.training.plan import Pace, describe, plan_of
from parl.training.run_state import RunState, rng_state, set_rng_state
from parl.training.stop import StopRequested
from parl.training.success_value import learner_reward
from parl.training.timing import LoopTimer

from parl.csv_schema import LEARNER_COLUMNS, TRAIN_COLUMNS, eval_columns

RB_KEYS = ["observation", "action", ("next", "observation"), ("next", "reward"), ("next", "done"),
           ("next", "terminated")]
# Run files a fresh start removes: what an attempt killed before its first checkpoint left.
RUN_FILES = ("train.csv", "eval.csv", "best.pt", "checkpoint.prev.pt")
# The actor weights of every evaluation whose success rate ties or beats the best so far, one file
# each (candidates/eval_<physics step>.pt, the format of best.pt): every selection rule's pick can
# be re-evaluated on held-out episodes after training (parl.replay.heldout).
CANDIDATES_DIR = "candidates"


def make_train_env(kw: dict, seed: int, num_envs: int = 1, backend: str = "serial"):
    """The training env: make_env itself for num_envs == 1; otherwise a ParallelEnv/SerialEnv of
    num_envs copies, worker i seeded with seed + i through its constructor (not the batched env's
    set_seed, which chains seeds: worker i + 1 gets the seed worker i's set_seed returns)."""
    if num_envs == 1:
        return make_env(**kw, seed=seed)
    cls = {"parallel": ParallelEnv, "serial": SerialEnv}[backend]
    # A functools.partial pickles natively: no EnvCreator, which would build a shadow env here and
    # refuses per-worker kwargs.
    return cls(num_envs, functools.partial(make_env, **kw),
               create_env_kwargs=[{"seed": seed + i} for i in range(num_envs)])


def drop_candidates_after(run_dir: Path, physics_step: int) -> None:
    """Remove the candidate weights of evaluations past `physics_step` (-1: all of them)."""
    for f in (Path(run_dir) / CANDIDATES_DIR).glob("eval_*.pt"):
        if int(f.stem.split("_")[1]) > physics_step:
            f.unlink()


def make_collector(env, policy, frames_per_batch: int, random_frames: int = 0) -> Collector:
    """The training Collector: endless batches of `frames_per_batch` decisions, random actions for
    the first `random_frames` (whole batches)."""
    # The MLP policy needs no InitTracker/recurrent-state transforms: opt out of auto-registration.
    # device: collection runs on the CPU whatever the learner's device (its policy is a CPU copy);
    # naming it makes env, policy and storing device equal, so the Collector skips a TensorDict
    # .to() per decision (~11 % of collection; batches identical).
    # track_traj_ids=False: nothing reads ("collector", "traj_ids") (episodes end at "done", the
    # replay buffer is uniform), and keeping them costs a copy and an update per decision (~8 % of
    # collection, docs/performance.md).
    return Collector(env, policy, frames_per_batch=int(frames_per_batch), total_frames=-1,
                     init_random_frames=random_frames or None, auto_register_policy_transforms=False,
                     device=torch.device("cpu"), track_traj_ids=False)


def make_replay_buffer(algo, device) -> TensorDictReplayBuffer:
    # One replay draw per update round, split into its gradient steps' batches: uniform with
    # replacement, so the same distribution as one draw per step (the buffer does not change within
    # a round), with one gather instead of n_upd.
    return TensorDictReplayBuffer(storage=LazyTensorStorage(int(algo.buffer_size), device=device),
                                  batch_size=int(algo.batch_size) * max(updates_per_batch(algo), 1))


def episode_rows(batch, st: RunState, t0: float) -> list[dict]:
    """train.csv rows of the episodes that ended in `batch` (flat, time-major), without the
    learner columns (Training.record_episodes adds them)."""
    nxt = batch["next"]
    cum = st.physics + torch.cumsum(nxt["physics_steps"].reshape(-1), 0)
    rows = []
    for i in torch.nonzero(nxt["done"].reshape(-1)).reshape(-1).tolist():
        err = nxt["goal_err_xy"][i]
        rows.append({"physics_step": int(cum[i]), "decision_step": st.decisions + i + 1,
                     "gradient_step": st.updates, "episode": st.episodes + len(rows) + 1,
                     "return": float(nxt["episode_reward"][i]), "success": int(nxt["success"][i]),
                     "final_distance": float(nxt["distance"][i]),
                     "endpoint_err_x": float(err[0]), "endpoint_err_y": float(err[1]),
                     "sim_error": int(nxt["sim_error"][i]), "wall_time": round(time.perf_counter() - t0, 3)})
    return rows


class Training:
    """One run's parts (built by `train`) and the steps of its loop."""

    def __init__(self, cfg: RunConfig, run_dir: Path, train_env, eval_env, learner, rb, st: RunState, logger, timer):
        self.cfg, self.run_dir = cfg, run_dir
        self.train_env, self.eval_env = train_env, eval_env
        self.learner, self.rb, self.st, self.logger, self.timer = learner, rb, st, logger, timer
        a = cfg.algo
        self.unit, self.budget = cfg.budget.unit, cfg.budget.amount
        self.schedule = cfg.schedule
        self.batch_size, self.n_upd = int(a.batch_size), updates_per_batch(a)
        self.interface = eval_env.base_env.interface
        self.dt = eval_env.base_env.sim.dt
        task = eval_env.base_env.task
        self.gamma, self.success_bonus, self.reward_at_rest = float(a.gamma), float(task.success_bonus), task.reward_at_rest
        self.success_value = a.success_value
        self.warm = warmup_decisions(a, min_decisions(cfg, self.interface.decision_steps))
        self.ckpt_every = float(cfg.top.checkpoint_every_s)
        self.config = cfg.tree
        self.train_rows = RowWriter(run_dir / "train.csv", TRAIN_COLUMNS)
        self.eval_rows = RowWriter(run_dir / "eval.csv", eval_columns(eval_env.base_env.task.name))
        (run_dir / "trajectories").mkdir(exist_ok=True)
        (run_dir / CANDIDATES_DIR).mkdir(exist_ok=True)
        self.seconds_before = dict(st.block_seconds)   # earlier sessions' block times
        self.start_clock()
        self.info: dict = {}
        self.pace = None   # parl.training.plan.Pace: one line with the measured rates (set by train)
        self.pbar = None   # the tqdm bar while run() runs (progress=true)

    def start_clock(self) -> None:
        """wall_time counts from here, plus the training seconds of earlier sessions."""
        self.t0 = time.perf_counter() - self.st.wall
        self.last_ckpt = time.perf_counter()

    def progress(self) -> int:
        return self.st.progress(self.unit)

    def block_seconds(self) -> dict[str, float]:
        """Wall seconds per timed block over the whole run so far (earlier sessions + this one)."""
        now = getattr(self.timer, "seconds", {})
        return {k: round(self.seconds_before.get(k, 0.0) + now.get(k, 0.0), 3)
                for k in sorted(set(self.seconds_before) | set(now))}

    # -- stages of a batch ------------------------------------------------------------------------
    def learner_stats(self) -> dict:
        """The last gradient step's LEARNER_COLUMNS (a resumed run: its checkpoint's, until its first)."""
        if not self.info:
            return dict(self.st.learner_stats)
        return {k: float(self.info[k]) for k in LEARNER_COLUMNS if k in self.info}

    def record_episodes(self, batch) -> None:
        rows = episode_rows(batch, self.st, self.t0)
        self.st.episodes += len(rows)
        if rows:
            stats = self.learner_stats()   # the LEARNER_COLUMNS, the same for every row of a batch
            for r in rows:
                r.update(stats)
            self.train_rows.write(rows)
            self.st.train_rows = self.train_rows.rows
            for r in rows:
                self.logger.log_scalar("train/return", r["return"], step=r["physics_step"])
                self.logger.log_scalar("train/success", r["success"], step=r["physics_step"])
        steps = batch["next", "physics_steps"].reshape(-1)
        self.st.physics += int(steps.sum())
        self.st.decisions += int(steps.numel())

    def learn(self, batch) -> None:
        """Extend the buffer with the batch; past the warm-up, one round of gradient steps."""
        st, timer = self.st, self.timer
        with timer.block("rb_extend"):
            flat = batch.reshape(-1)
            data = flat.select(*RB_KEYS)
            # the learner's reward (algo.success_value): a new tensor, the batch's own stays the env's;
            # credited at successes only (a task's other ends, surface following's abort, are terminal)
            data["next", "reward"] = learner_reward(data["next", "reward"], flat["next", "success"], self.gamma,
                                                    self.success_bonus, self.success_value, self.reward_at_rest)
            self.rb.extend(data)
        if not (st.decisions > self.warm and len(self.rb) >= self.batch_size):
            return
        if self.n_upd:
            with timer.block("rb_sample"):
                sample = self.rb.sample()
            for b in sample.split(self.batch_size):
                with timer.block("update"):
                    self.info = self.learner.update(b)
                st.updates += 1
        self.learner.sync_policy()
        if self.info and st.updates % 100 < self.n_upd:
            for k, v in self.info.items():
                self.logger.log_scalar(f"train/{k}", float(v), step=st.physics)

    # -- evaluation and checkpoints -----------------------------------------------------------
    def evaluate(self) -> None:
        """The grid evaluation: eval.csv rows, trajectories, logged aggregates, best.pt if better."""
        st, e = self.st, self.cfg.eval
        with self.timer.block("eval"):
            rows, trajs = evaluate(self.eval_env, self.learner.deterministic_policy(), list(e.grid_mm),
                                   int(e.trials), int(e.seed), self.dt, on_episode=self.show_evaluation)
        self.timer.count("eval_physics_steps", sum(len(tr["t"]) for tr in trajs))
        for r in rows:
            r.update(physics_step=st.physics, decision_step=st.decisions, gradient_step=st.updates)
        self.eval_rows.write(rows)
        st.eval_rows = self.eval_rows.rows
        every = max(1, int(round(1.0 / (self.dt * float(e.save_trajectory_hz)))))
        packed = pack_trajectories(trajs, rows, every)
        write_atomic(self.run_dir / "trajectories" / f"eval_{st.physics:09d}.npz",
                     lambda f: np.savez_compressed(f, **packed))
        agg = aggregate(rows)
        st.last_eval_success = agg["success_rate"]
        for k in ("success_rate", *logged_metrics()):
            self.logger.log_scalar(f"eval/{k}", float(agg[k]), step=st.physics)
        score = checkpoint_score(agg["success_rate"], agg["final_distance"])   # the one rule (selection.py)
        ties_or_beats = st.best is None or score[0] >= st.best["score"][0]
        better = is_better(score, st.best and st.best["score"])
        if ties_or_beats or better:
            # plain floats and tensors only: the file loads with torch.load(weights_only=True)
            entry = {"actor": self.learner.policy.state_dict(), "physics_step": st.physics,
                     "decision_step": st.decisions, "gradient_step": st.updates,
                     "eval": {k: float(v) for k, v in agg.items()}, "config": self.config}
            with self.timer.block("checkpoint"):
                if ties_or_beats:
                    save_atomic(entry, self.run_dir / CANDIDATES_DIR / f"eval_{st.physics:09d}.pt")
                if better:
                    st.best = {"score": list(score), "physics_step": st.physics, "decision_step": st.decisions}
                    save_atomic(entry, self.run_dir / "best.pt")
        st.evals_done += 1

    def checkpoint(self, kind: str) -> None:
        self.st.wall = time.perf_counter() - self.t0
        self.st.block_seconds = self.block_seconds()
        self.st.learner_stats = self.learner_stats()
        with self.timer.block("checkpoint"):
            save_atomic({**self.learner.state_dict(), "replay_buffer": self.rb.state_dict(),
                         "counters": self.st.as_dict(), "rng": rng_state(self.train_env), "kind": kind,
                         "config": self.config}, self.run_dir / "checkpoint.pt", keep_previous=True)
        self.last_ckpt = time.perf_counter()

    def after_batch(self, collector, stop: StopRequested) -> None:
        """Evaluate when due (then checkpoint and reset the env), else checkpoint on a signal or
        when checkpoint_every_s passed."""
        if self.schedule.is_due(self.progress(), self.st.next_eval):
            self.evaluate()
            self.st.next_eval = self.schedule.next_due(self.progress())
            self.checkpoint("eval")
            collector.reset()
        elif stop.flag:
            self.checkpoint("signal")
        elif self.ckpt_every > 0 and time.perf_counter() - self.last_ckpt >= self.ckpt_every:
            self.checkpoint("interval")   # no env reset: the trajectory goes on undisturbed

    # -- the loop -------------------------------------------------------------------------------
    def run(self, collector, resumed: bool, stop: StopRequested, pbar=None) -> None:
        self.pbar = pbar
        self.start_clock()
        if not resumed and self.schedule.at_start:
            self.evaluate()
            self.checkpoint("eval")
            collector.reset()
        it = iter(collector)
        while self.progress() < self.budget and not stop.flag:
            with self.timer.block("collect"):
                batch = next(it)
            if batch.ndim > 1:   # [num_envs, F / num_envs] -> [F], time-major (see the module doc)
                batch = batch.transpose(0, 1).reshape(-1)
            self.record_episodes(batch)
            self.learn(batch)
            self.report_pace(pbar)
            self.after_batch(collector, stop)
            if pbar is not None:   # after the evaluation: the bar ends on the run's last figure
                self.update_progress_bar(pbar)
            if stop.flag:
                break

    def show_evaluation(self, done: int, total: int) -> None:
        """The bar during an evaluation (~1-2 s an episode, a minute for 27): which episode, so it
        never stands still for the whole evaluation (at the run's start before any batch, too)."""
        if self.pbar is not None:   # redrawn at once on a terminal; a log file keeps its throttle
            self.pbar.set_postfix_str(f"evaluating: episode {done}/{total}", refresh=console.is_terminal(sys.stderr))

    def report_pace(self, pbar) -> None:
        line = self.pace.observe(self.st, self.timer) if self.pace is not None else None
        if line is not None:
            (pbar.write if pbar is not None else functools.partial(print, file=sys.stderr, flush=True))(line)

    def update_progress_bar(self, pbar) -> None:
        st = self.st
        last = "none" if st.last_eval_success is None else f"{100 * st.last_eval_success:.1f}%"
        pbar.update(min(self.progress(), self.budget) - pbar.n)
        pbar.set_postfix(phys=st.physics, dec=st.decisions, upd=st.updates, ep=st.episodes,
                         eval_succ=last, refresh=False)

    def time_shares(self) -> dict:
        """Where the run's wall clock went: seconds per timed block over all sessions, the rest
        ("other": env resets, CSV and logger writes, the Python loop) and each one's share."""
        return _shares(self.block_seconds(), time.perf_counter() - self.t0)

    def close(self) -> None:
        self.train_rows.close()
        self.eval_rows.close()

    def summary(self, stop: StopRequested, code_versions: dict) -> dict:
        st = self.st
        finished = self.progress() >= self.budget
        single = self.train_env.batch_size.numel() == 1
        return {"run_dir": str(self.run_dir), "action": self.interface.name, "seed": self.cfg.top.seed,
                "budget": {"unit": self.unit, "amount": self.budget}, "finished": finished,
                "physics_steps": st.physics, "decisions": st.decisions, "episodes": st.episodes,
                "updates": st.updates, "wall_time_s": round(time.perf_counter() - self.t0, 2),
                "time_s": self.time_shares(),
                "interrupted": not finished,   # the loop only stops early on a signal
                "signal": stop.signal_name, "last_eval_success": st.last_eval_success, "best": st.best,
                "sim_errors": self.train_env.base_env.sim_errors if single else None, "versions": code_versions}


def _shares(seconds: dict[str, float], wall: float) -> dict:
    other = max(0.0, wall - sum(seconds.values()))
    return {"blocks": seconds, "other": round(other, 3),
            "share": {k: round(v / wall, 4) for k, v in {**seconds, "other": other}.items()} if wall > 0 else {}}


def progress_bar(cfg: RunConfig, st: RunState, interface):
    """tqdm's rate and ETA in budget.unit, over this session (the bar starts at the resumed count)."""
    unit, budget = cfg.budget.unit, cfg.budget.amount
    return tqdm(total=budget, initial=min(st.progress(unit), budget),
                unit=" decisions" if unit == "decisions" else " physics steps", unit_scale=True,
                desc=f"{interface.name} s{cfg.top.seed}", **progress_bar_options())


def announce_plan(cfg: RunConfig, interface, resumed_at: int = 0) -> Pace:
    """Print the run plan (parl.training.plan) on stderr, and the bf16-on-this-CPU warning where it
    applies (parl.agents.cpu_bf16); the Pace that reports the measured rates."""
    plan = plan_of(cfg, interface)
    print(describe(plan, cfg.top.seed, resumed_at), file=sys.stderr, flush=True)
    warning = bf16_warning(cfg.algo, cfg.top.device)
    if warning:
        print(warning, file=sys.stderr, flush=True)
    return Pace(plan)


def check_resume_rows(run_dir: Path, counters: dict) -> None:
    """CheckpointError unless train.csv and eval.csv hold at least the checkpoint's row counts
    (the resume cuts them back to exactly those; fewer would continue with a gap)."""
    for name, key in (("train.csv", "train_rows"), ("eval.csv", "eval_rows")):
        want, have = int(counters.get(key, 0)), count_rows(Path(run_dir) / name)
        if have < want:
            raise CheckpointError(f"{Path(run_dir) / name}: {have} rows, the checkpoint counts {want}: rows were "
                                  "lost after the checkpoint was written; continuing would leave a gap. Restore the "
                                  "file, or start the run afresh in another run dir")


def _warn(msg: str) -> None:
    print(f"parl: warning: {msg}", file=sys.stderr)


def train(cfg, run_dir: Path, timer=None, resume_from: tuple[dict, Path] | None = None) -> dict:
    """Train (or continue, if run_dir holds a checkpoint.pt) the run of `cfg` (its RunConfig, built
    once at the entry point, or a composed config, validated here); returns the summary
    also written to summary.json (with "time_s": where the wall clock went, over all sessions).
    `timer`: the parl.training.timing.LoopTimer that times the blocks (default: a new one).
    `resume_from`: the (checkpoint, file) of load_resume_checkpoint, when the caller read it
    already. CheckpointError when the run dir's checkpoint or CSVs cannot be continued."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    timer = timer if timer is not None else LoopTimer()   # ~1 us per block: always on (summary.json "time_s")
    quiet_torchrl()
    code_versions = versions()   # at the start: the code this run imported, not HEAD when it ends
    cfg = typed(cfg)   # the typed parts: cfg.top, cfg.algo, cfg.eval, cfg.logger, cfg.env; cfg.tree is stored
    top, a, e = cfg.top, cfg.algo, cfg.eval
    torch.set_num_threads(top.torch_threads)
    torch.manual_seed(top.seed)
    np.random.seed(top.seed)
    use_metrics(e.metrics)   # the metric plugins eval.metrics names (registered when validated; again for callers)

    # envs: training (maybe batched) and one evaluation env
    kw = cfg.env
    num_envs = a.num_envs
    train_env = make_train_env(kw, top.seed, num_envs, a.collector_backend)
    eval_env = make_env(**kw, seed=e.seed)

    # learner (algo.name, parl.agents.learner) and replay buffer, on the learner device
    device = resolve_device(top.device)
    learner = build_learner(a, train_env if num_envs == 1 else eval_env, device)
    rb = make_replay_buffer(a, device)

    # run state: fresh, or restored from checkpoint.pt (learner, buffer, counters, CSV rows)
    st = RunState(next_eval=cfg.schedule.first_due)
    if resume_from is None:
        resume_from = load_resume_checkpoint(run_dir, top.resume_checkpoint, warn=_warn)
    resumed = resume_from is not None
    ck = None
    if not resumed:
        for name in RUN_FILES:
            (run_dir / name).unlink(missing_ok=True)
        drop_candidates_after(run_dir, -1)
    else:
        ck = resume_from[0]
        check_resume_rows(run_dir, ck["counters"])
        learner.load_state_dict(ck)
        rb.load_state_dict(ck["replay_buffer"])
        st = RunState.from_dict({**st.as_dict(), **ck["counters"]})
        truncate_rows(run_dir / "train.csv", st.train_rows)
        truncate_rows(run_dir / "eval.csv", st.eval_rows)
        drop_candidates_after(run_dir, st.physics)   # written after the checkpoint: evaluated again
        set_aside_skipped_checkpoint(run_dir, resume_from[1])

    # CSV writers and logger
    logger = make_logger(cfg.logger, run_dir, top.run_name, cfg.tree)
    training = Training(cfg, run_dir, train_env, eval_env, learner, rb, st, logger, timer)
    training.pace = announce_plan(cfg, training.interface, st.progress(cfg.budget.unit) if resumed else 0)

    # collector: random actions for the rest of the warm-up (whole batches), then the policy
    F = a.frames_per_batch
    warm_left = -(-max(0, training.warm - st.decisions) // F) * F
    collector = make_collector(train_env, learner.collection_policy, F, warm_left)
    if resumed:
        set_rng_state(train_env, ck["rng"])
    collector.reset()

    pbar = progress_bar(cfg, st, training.interface) if top.progress else None
    with StopRequested() as stop:
        training.run(collector, resumed, stop, pbar)
    collector.shutdown()
    if pbar is not None:
        pbar.close()
    training.close()
    summary = training.summary(stop, code_versions)
    text = json.dumps(summary, indent=2, default=float)
    write_atomic(run_dir / "summary.json", lambda f: f.write(text), mode="w")
    return summary
