"""The training loop: Collector -> replay buffer -> SAC updates, periodic grid evaluation,
checkpoints, CSV rows. Budget and evaluation period are counted in `budget.unit`: policy
decisions (the text's environment steps) or 1 kHz physics steps (equal simulated time); the run
stops at the first batch boundary at or past `budget.amount`, so it overshoots by less than one
batch (algo.frames_per_batch decisions). train.csv and eval.csv carry both counters and the
gradient steps made so far.

Checkpoints (checkpoint.pt, atomic) are of three kinds, all at batch boundaries:
- "eval": right after each evaluation; the training env is then reset, in the uninterrupted run
  as in a resumed one. With the RNG states restored, a run resumed from such a checkpoint
  regenerates exactly the rows an uninterrupted run writes (train.csv's wall_time column aside).
  This holds for algo.num_envs == 1 only.
- "interval": every `checkpoint_every_s` wall-clock seconds. It does not reset the env, so it
  leaves the uninterrupted run's trajectory untouched (same-seed runs stay identical whatever
  the wall clock does); a run resumed from it starts a new episode (the one in progress is cut),
  so from there on it is a valid continuation but not bit-identical to the uninterrupted run.
- "signal": SIGINT, SIGTERM or SIGUSR2 (what Slurm/submitit send before preemption or timeout)
  set a flag; the loop checkpoints at the next batch boundary and returns (interrupted). Resume
  as from an "interval" checkpoint.
In every case no row is lost or duplicated: on resume the CSVs are cut back to the row counts
stored in the checkpoint.

Multi-core collection (algo.num_envs > 1): the Collector drives a ParallelEnv (one worker process
per env) or a SerialEnv (algo.collector_backend) of make_env, worker i seeded with seed + i. Its
batches are [num_envs, F / num_envs]; they are flattened time-major (step 0 of env 0, 1, ..., then
step 1 ...), so train.csv rows are ordered by collection step, then env index, and the cumulated
physics_step of a row counts every env's steps up to that point. The simulators' RNGs live in the
workers and are not checkpointed: a resumed run continues correctly but not bit-exactly.
Evaluation always uses one separate env.
"""
from __future__ import annotations

import copy
import functools
import json
import signal
import time
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs import ParallelEnv, SerialEnv

from parl.agents.sac import collection_policy, make_actor_critic, make_sac, resolve_device, sac_update
from parl.config import env_kwargs, min_decisions, updates_per_batch, warmup_decisions
from parl.envs.factory import make_env
from parl.evaluation.grid import evaluate, pack_trajectories
from parl.evaluation.metrics import aggregate
from parl.evaluation.selection import checkpoint_score, is_better
from parl.provenance import versions
from parl.training.checkpoint import load, save_atomic
from parl.training.csv_rows import RowWriter, truncate_rows
from parl.training.loggers import make_logger
from parl.training.schema import EVAL_COLUMNS, TRAIN_COLUMNS

RB_KEYS = ["observation", "action", ("next", "observation"), ("next", "reward"), ("next", "done"),
           ("next", "terminated")]


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGUSR2)


class StopRequested:
    """SIGINT/SIGTERM/SIGUSR2 set a flag; the loop checkpoints at the next batch boundary and
    returns. The handlers in place before (e.g. submitit's requeue handler) are restored on exit;
    parl.main then passes a SIGTERM/SIGUSR2 on to them."""

    def __init__(self):
        self.flag = False
        self.signum = None
        self._old = {}

    def __enter__(self):
        for s in STOP_SIGNALS:
            self._old[s] = signal.signal(s, self._handle)
        return self

    def _handle(self, signum, frame):
        if self.flag and signum == signal.SIGINT:  # second Ctrl-C: give up immediately
            raise KeyboardInterrupt
        if not self.flag:
            self.flag, self.signum = True, signum

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)


def rng_state(train_env) -> dict:
    # A batched train env keeps its simulators' RNGs in the workers: not saved (no exact resume).
    sim = None if train_env.batch_size.numel() > 1 else train_env.base_env.sim.rng.bit_generator.state
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "sim": sim}


def set_rng_state(train_env, st: dict) -> None:
    torch.set_rng_state(st["torch"])
    np.random.set_state(st["numpy"])
    if st.get("sim") is not None and train_env.batch_size.numel() == 1:
        train_env.base_env.sim.rng.bit_generator.state = st["sim"]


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


def _policy_sync(actor, policy):
    """Copies the learner's actor weights into the CPU policy (a no-op when they are one module)."""
    if policy is actor:
        return lambda: None
    src, dst = TensorDict.from_module(actor).data, TensorDict.from_module(policy).data

    def sync():
        dst.update_(src)
    return sync


def train(cfg, run_dir: Path) -> dict:
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    code_versions = versions()   # at the start: the code this run imported, not HEAD when it ends
    torch.set_num_threads(int(cfg.torch_threads))
    torch.manual_seed(int(cfg.seed))
    np.random.seed(int(cfg.seed))
    a, e = cfg.algo, cfg.eval
    kw = env_kwargs(cfg)
    num_envs = int(a.get("num_envs", 1))
    train_env = make_train_env(kw, int(cfg.seed), num_envs, str(a.get("collector_backend", "serial")))
    eval_env = make_env(**kw, seed=int(e.seed))
    iface = eval_env.base_env.interface
    dt = eval_env.base_env.sim.dt

    actor, qvalue = make_actor_critic(train_env if num_envs == 1 else eval_env, a.hidden_sizes)
    # Learner (networks, replay storage, update) on `device`; collection and evaluation run `policy`
    # on the CPU: the actor itself on a CPU learner, else a CPU copy synced once per batch.
    device = resolve_device(str(cfg.get("device", "cpu")))
    policy = actor
    if device.type != "cpu":
        actor, qvalue = copy.deepcopy(actor).to(device), qvalue.to(device)
    loss, target_updater, optimizer = make_sac(
        actor, qvalue, a.gamma, a.tau, a.lr, a.alpha_init, loss=str(a.get("loss", "fast")),
        matmul_precision=str(a.get("matmul_precision", "fp32")), compile=bool(a.get("compile", False)),
        cudagraphs=bool(a.get("cudagraphs", False)))
    sync_policy = _policy_sync(actor, policy)
    # One replay draw per update round, split into its gradient steps' batches: uniform with
    # replacement, so the same distribution as one draw per step (the buffer does not change within
    # a round), with one gather instead of n_upd.
    n_upd = updates_per_batch(a)
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(int(a.buffer_size), device=device),
                                batch_size=int(a.batch_size) * max(n_upd, 1))

    ckpt_path = run_dir / "checkpoint.pt"
    unit, budget, every = str(cfg.budget.unit), int(cfg.budget.amount), int(e.every)
    st = {"physics": 0, "decisions": 0, "episodes": 0, "updates": 0, "next_eval": every,
          "train_rows": 0, "eval_rows": 0, "wall": 0.0, "best": None, "evals_done": 0}
    resumed = ckpt_path.exists()
    ck = None
    if not resumed:   # a fresh start: what an attempt killed before its first checkpoint left goes
        for name in ("train.csv", "eval.csv", "best.pt"):
            (run_dir / name).unlink(missing_ok=True)
    if resumed:
        ck = load(ckpt_path)
        loss.load_state_dict(ck["loss"])
        optimizer.load_state_dict(ck["optimizer"])
        rb.load_state_dict(ck["replay_buffer"])
        sync_policy()
        st.update(ck["counters"])
        truncate_rows(run_dir / "train.csv", st["train_rows"])
        truncate_rows(run_dir / "eval.csv", st["eval_rows"])
    train_rows = RowWriter(run_dir / "train.csv", TRAIN_COLUMNS)
    eval_rows = RowWriter(run_dir / "eval.csv", EVAL_COLUMNS)
    (run_dir / "trajectories").mkdir(exist_ok=True)
    logger = make_logger(cfg.logger.backend, run_dir, cfg.run_name, cfg.logger.get("project", "parl"),
                         OmegaConf.to_container(cfg, resolve=True))

    F = int(a.frames_per_batch)
    warm = warmup_decisions(a, min_decisions(cfg, iface.decision_steps))
    warm_left = max(0, warm - st["decisions"])
    warm_left = -(-warm_left // F) * F
    # The MLP policy needs no InitTracker/recurrent-state transforms: opt out of auto-registration.
    collector = Collector(train_env, collection_policy(policy), frames_per_batch=F, total_frames=-1,
                          init_random_frames=warm_left or None, auto_register_policy_transforms=False)
    if resumed:
        set_rng_state(train_env, ck["rng"])
    collector.reset()

    def done_so_far() -> int:   # progress in budget.unit
        return st["decisions"] if unit == "decisions" else st["physics"]

    t0 = time.perf_counter() - st["wall"]
    last_ckpt = time.perf_counter()
    ckpt_every = float(cfg.get("checkpoint_every_s", 0) or 0)
    last_eval = {"success_rate": st.get("last_eval_success", float("nan"))}
    pbar = None
    if cfg.progress:
        from tqdm import tqdm
        # tqdm's rate and ETA are in budget.unit, measured over this session (the bar starts at
        # the resumed count).
        pbar = tqdm(total=budget, initial=min(done_so_far(), budget), unit=" decisions" if unit == "decisions"
                    else " physics steps", unit_scale=True, desc=f"{iface.name} s{cfg.seed}", dynamic_ncols=True)

    def do_eval():
        nonlocal last_eval
        policy.eval()
        rows, trajs = evaluate(eval_env, policy, list(e.grid_mm), int(e.trials), int(e.seed), dt)
        policy.train()
        for r in rows:
            r.update(physics_step=st["physics"], decision_step=st["decisions"], gradient_step=st["updates"])
        eval_rows.write(rows)
        st["eval_rows"] = eval_rows.rows
        every = max(1, int(round(1.0 / (dt * float(e.save_trajectory_hz)))))
        np.savez_compressed(run_dir / "trajectories" / f"eval_{st['physics']:09d}.npz",
                            **pack_trajectories(trajs, rows, every))
        agg = aggregate(rows)
        last_eval = agg
        st["last_eval_success"] = agg["success_rate"]
        for k in ("success_rate", "final_distance", "peak_force", "torque_variation", "rms_acceleration",
                  "path_length"):
            logger.log_scalar(f"eval/{k}", float(agg[k]), step=st["physics"])
        score = checkpoint_score(agg["success_rate"], agg["final_distance"])   # the one rule (selection.py)
        if is_better(score, st["best"] and st["best"]["score"]):
            st["best"] = {"score": list(score), "physics_step": st["physics"], "decision_step": st["decisions"]}
            save_atomic({"actor": policy.state_dict(), "physics_step": st["physics"], "decision_step": st["decisions"],
                         "gradient_step": st["updates"], "eval": agg,
                         "config": OmegaConf.to_container(cfg, resolve=True)}, run_dir / "best.pt")
        st["evals_done"] += 1

    def checkpoint(kind: str):
        nonlocal last_ckpt
        st["wall"] = time.perf_counter() - t0
        save_atomic({"loss": loss.state_dict(), "optimizer": optimizer.state_dict(),
                     "replay_buffer": rb.state_dict(), "counters": dict(st), "rng": rng_state(train_env),
                     "kind": kind, "config": OmegaConf.to_container(cfg, resolve=True)}, ckpt_path)
        last_ckpt = time.perf_counter()

    info = {}
    with StopRequested() as stop:
        if not resumed and e.at_start:
            do_eval()
            checkpoint("eval")
            collector.reset()
        it = iter(collector)
        while done_so_far() < budget and not stop.flag:
            batch = next(it)
            if batch.ndim > 1:   # [num_envs, F / num_envs] -> [F], time-major (see the module doc)
                batch = batch.transpose(0, 1).reshape(-1)
            nxt = batch["next"]
            steps = nxt["physics_steps"].reshape(-1)
            done = nxt["done"].reshape(-1)
            cum = st["physics"] + torch.cumsum(steps, 0)
            rows = []
            for i in torch.nonzero(done).reshape(-1).tolist():
                st["episodes"] += 1
                err = nxt["goal_err_xy"][i]
                rows.append({"physics_step": int(cum[i]), "decision_step": st["decisions"] + i + 1,
                             "gradient_step": st["updates"], "episode": st["episodes"], "return": float(nxt["episode_reward"][i]),
                             "success": int(nxt["success"][i]), "final_distance": float(nxt["distance"][i]),
                             "endpoint_err_x": float(err[0]), "endpoint_err_y": float(err[1]),
                             "sim_error": int(nxt["sim_error"][i]), "wall_time": round(time.perf_counter() - t0, 3)})
            if rows:
                train_rows.write(rows)
                st["train_rows"] = train_rows.rows
                for r in rows:
                    logger.log_scalar("train/return", r["return"], step=r["physics_step"])
                    logger.log_scalar("train/success", r["success"], step=r["physics_step"])
            st["physics"] = int(cum[-1])
            st["decisions"] += int(steps.numel())
            rb.extend(batch.reshape(-1).select(*RB_KEYS))
            if st["decisions"] > warm and len(rb) >= int(a.batch_size):
                for b in (rb.sample().split(int(a.batch_size)) if n_upd else ()):
                    info = sac_update(loss, target_updater, optimizer, b)
                    st["updates"] += 1
                sync_policy()
                if info and st["updates"] % 100 < n_upd:
                    for k, v in info.items():
                        logger.log_scalar(f"train/{k}", float(v), step=st["physics"])
            if pbar is not None:
                pbar.update(min(done_so_far(), budget) - pbar.n)
                pbar.set_postfix(phys=st["physics"], dec=st["decisions"], upd=st["updates"], ep=st["episodes"],
                                 eval_succ=f"{last_eval['success_rate']:.2f}", refresh=False)
            if done_so_far() >= st["next_eval"] or done_so_far() >= budget:
                do_eval()
                while st["next_eval"] <= done_so_far():
                    st["next_eval"] += every
                checkpoint("eval")
                collector.reset()
            elif stop.flag:
                checkpoint("signal")
            elif ckpt_every > 0 and time.perf_counter() - last_ckpt >= ckpt_every:
                checkpoint("interval")   # no env reset: the trajectory goes on undisturbed
            if stop.flag:
                break
    collector.shutdown()
    if pbar is not None:
        pbar.close()
    train_rows.close()
    eval_rows.close()
    wall = time.perf_counter() - t0
    finished = done_so_far() >= budget
    interrupted = not finished   # the loop only stops early on a signal
    summary = {"run_dir": str(run_dir), "action": iface.name, "seed": int(cfg.seed),
               "budget": {"unit": unit, "amount": budget}, "finished": finished,
               "physics_steps": st["physics"], "decisions": st["decisions"], "episodes": st["episodes"],
               "updates": st["updates"], "wall_time_s": round(wall, 2),
               "interrupted": interrupted,
               "signal": signal.Signals(stop.signum).name if stop.signum is not None else None,
               "last_eval_success": st.get("last_eval_success"), "best": st["best"],
               "sim_errors": train_env.base_env.sim_errors if num_envs == 1 else None, "versions": code_versions}
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    return summary
