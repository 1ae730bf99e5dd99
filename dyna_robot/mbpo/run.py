"""One MBPO (or model-free SAC) run: the Dyna loop trial by trial, with evaluation,
metrics, checkpoints and a guard against non-finite numbers.

``train(config, seed, out_dir)`` calls ``dyna.run_dyna`` -- the very loop the lookup-table
agent of report §3 runs -- once per trial, with MBPO's parts (``parts``). Between trials,
where nothing is in flight, it evaluates the policy, streams a row of metrics to
``metrics.csv``, and saves a checkpoint (networks, optimisers, buffers, generator states,
counters; written to a temporary file, then renamed). ``resume=True`` continues from the
checkpoint: the interrupted trial is run again from its start, so no real transition is
lost or doubled and the run ends at the same step count.
"""

from __future__ import annotations

import csv
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch

from ..dyna import run_dyna
from .config import MBPOConfig
from .ensemble import NonFiniteError
from .parts import EnsembleModel, NoModel, RobotWorld, SACLearner, SimulatorModel

OBS_DIM, ACT_DIM = 4, 2
EVAL_SEED_OFFSET = 100_000  # evaluation trials use seeds apart from the training world's
COLUMNS = ("step", "trials", "updates", "wall_s", "cpu_s", "eval_success", "eval_return",
           "eval_steps", "train_success", "train_return", "rollout_length", "model_fits",
           "model_holdout_mse", "model_epochs", "disagreement_first", "disagreement_last",
           "model_buffer", "critic_loss", "alpha", "entropy")


def evaluate(learner: SACLearner, config: MBPOConfig, seed: int) -> dict:
    """``eval_episodes`` trials with the policy's mean action; each trial has its own fixed
    seed, so every evaluation of a run (and every run of a seed) meets the same noise."""
    env = config.make_env()
    returns, successes, steps = [], [], []
    for i in range(config.eval_episodes):
        obs, _ = env.reset(seed=seed + EVAL_SEED_OFFSET + i)
        getattr(learner, "new_trial", lambda: None)()  # MPC: no warm start from another trial
        total, done, t = 0.0, False, 0
        while not done and t < config.max_episode_steps:
            obs, reward, done, _, _ = env.step(learner.mean_action(obs[None])[0])
            total += reward
            t += 1
        returns.append(total)
        successes.append(done)
        steps.append(t)
    return {"eval_success": float(np.mean(successes)), "eval_return": float(np.mean(returns)),
            "eval_steps": float(np.mean(steps))}


class Checkpoint:
    """Atomic save and load of a run's whole state."""

    def __init__(self, path: Path):
        self.path = path

    def save(self, state: dict) -> None:
        tmp = self.path.with_name(self.path.name + ".tmp")
        torch.save(state, tmp)
        os.replace(tmp, self.path)

    def load(self) -> dict | None:
        if not self.path.exists():
            return None
        # our own file, holding numpy arrays and generator states besides tensors
        return torch.load(self.path, map_location="cpu", weights_only=False)


def _keep_rows(path: Path, n_rows: int) -> None:
    """Cut the metrics file back to its header and first ``n_rows`` rows (a resumed run
    rewrites what came after its checkpoint)."""
    if not path.exists():
        return
    with open(path, newline="") as f:  # keep the csv module's line endings as they are
        lines = f.read().splitlines(keepends=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as f:
        f.write("".join(lines[:1 + n_rows]))
    os.replace(tmp, path)


def train(config: MBPOConfig, seed: int, out_dir: str | Path, *, resume: bool = False,
          progress: bool = True, label: str = "mbpo") -> dict:
    """Run to ``config.total_steps`` real steps; return the metrics rows and a summary.

    Writes ``config.json``, ``metrics.csv`` and ``checkpoint.pt`` into ``out_dir``. A
    non-finite loss or prediction stops the run with ``NonFiniteError``; the last good
    checkpoint is left as it was.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    if config.device.startswith("cuda") and not torch.cuda.is_available():
        raise RuntimeError("--device cuda was asked for, but torch sees no GPU here")
    world = RobotWorld(config, seed)
    if config.learner == "mpc":
        from ..mpc.agent import MPCLearner  # issue 8: plan at every step instead of replaying
        learner = MPCLearner(config, OBS_DIM, ACT_DIM, seed, world.is_terminal)
    else:
        learner = SACLearner(config, OBS_DIM, ACT_DIM, seed, world.is_terminal)
    if not config.use_model:
        model = NoModel()
    elif config.world_model == "simulator":
        model = SimulatorModel(config, learner.real, seed)
    else:
        model = EnsembleModel(config, OBS_DIM, ACT_DIM, seed, learner.real)
    if config.learner == "mpc":
        learner.model = model  # the planner searches with the world model part
    n_hypothetical = 1 if config.use_model and config.learner == "sac" else 0
    rng = np.random.default_rng(seed)  # the loop's own generator (these parts draw from theirs)
    checkpoint = Checkpoint(out / "checkpoint.pt")
    metrics_path = out / "metrics.csv"
    identity = {"config": config.to_dict(), "seed": seed}
    rows: list[dict] = []
    loop = {"next_eval": 0, "next_checkpoint": config.checkpoint_every, "elapsed_wall": 0.0,
            "elapsed_cpu": 0.0, "trials": 0}
    saved = checkpoint.load() if resume else None
    if saved is not None:
        # a setting added to MBPOConfig after the checkpoint was written takes its default,
        # which is the behaviour the run had (new settings default to the old behaviour)
        then = {"config": MBPOConfig.from_dict(saved["identity"]["config"]).to_dict(),
                "seed": saved["identity"]["seed"]}
        if then != identity:
            raise ValueError(f"{checkpoint.path} belongs to another run (seed "
                             f"{saved['identity']['seed']}, other settings); remove it or choose "
                             "another folder")
        learner.load_state_dict(saved["learner"])
        model.load_state_dict(saved["model"])
        world.load_state_dict(saved["world"])
        rng.bit_generator.state = saved["rng"]
        loop, rows = saved["loop"], saved["rows"]
        _keep_rows(metrics_path, len(rows))
    else:
        with open(metrics_path, "w", newline="") as f:
            csv.writer(f).writerow(COLUMNS)
    (out / "config.json").write_text(json.dumps({**identity, "label": label}, indent=2))
    started_wall = time.perf_counter() - loop["elapsed_wall"]
    started_cpu = time.process_time() - loop["elapsed_cpu"]

    def state() -> dict:
        return {"identity": identity, "learner": learner.state_dict(), "model": model.state_dict(),
                "world": world.state_dict(), "rng": rng.bit_generator.state, "loop": dict(loop),
                "rows": list(rows)}

    def record() -> None:
        row = {"step": learner.real_steps, "trials": loop["trials"], "updates": learner.updates,
               "wall_s": time.perf_counter() - started_wall, "cpu_s": time.process_time() - started_cpu,
               **evaluate(learner, config, seed)}
        recent = world.finished[-10:]
        row["train_success"] = float(np.mean([f[1] for f in recent])) if recent else float("nan")
        row["train_return"] = float(np.mean([f[0] for f in recent])) if recent else float("nan")
        row["rollout_length"] = config.rollout_length(learner.real_steps) if n_hypothetical else 0
        fit = getattr(model, "last_fit", None)
        row["model_fits"] = getattr(model, "fits", 0)
        row["model_holdout_mse"] = fit.holdout_mse if fit else float("nan")
        row["model_epochs"] = fit.epochs if fit else 0
        depth = np.array(model.take_disagreement() if n_hypothetical else [np.nan])
        seen = depth[np.isfinite(depth)]
        row["disagreement_first"] = float(seen[0]) if len(seen) else float("nan")
        row["disagreement_last"] = float(seen[-1]) if len(seen) else float("nan")
        row["model_buffer"] = len(learner.model_buffer) if n_hypothetical else 0
        for name in ("critic_loss", "alpha", "entropy"):
            row[name] = learner.last_losses.get(name, float("nan"))
        rows.append(row)
        with open(metrics_path, "a", newline="") as f:
            csv.writer(f).writerow([row[c] for c in COLUMNS])
        if progress:
            print(f"[{label} seed {seed}] step {row['step']}/{config.total_steps}  eval success "
                  f"{row['eval_success']:.1f}  return {row['eval_return']:.2f}  "
                  f"k {row['rollout_length']}  {row['wall_s']:.0f} s", file=sys.stderr, flush=True)

    try:
        while True:
            if learner.real_steps >= loop["next_eval"]:
                record()
                loop["next_eval"] = learner.real_steps + config.eval_every
            if config.checkpoint_every and learner.real_steps >= loop["next_checkpoint"]:
                loop["elapsed_wall"] = time.perf_counter() - started_wall
                loop["elapsed_cpu"] = time.process_time() - started_cpu
                checkpoint.save(state())
                loop["next_checkpoint"] = learner.real_steps + config.checkpoint_every
            if learner.real_steps >= config.total_steps:
                break
            # one trial of the report's loop (§1), with MBPO's parts: every real step is
            # followed by one hypothetical experience -- a batch of k-step branches
            limit = min(config.max_episode_steps, config.total_steps - learner.real_steps)
            getattr(learner, "new_trial", lambda: None)()
            run_dyna(world, model, learner, n_trials=1, rng=rng,
                              n_hypothetical=n_hypothetical,
                              max_steps_per_trial=limit, skip_idle_planning=False,
                              rollout_length=config.rollout_length(learner.real_steps))
            loop["trials"] += 1
            if learner.real_steps >= config.total_steps and learner.real_steps < loop["next_eval"]:
                loop["next_eval"] = learner.real_steps  # always measure the end
    except NonFiniteError as error:
        kept = (f"the last good checkpoint is kept at {checkpoint.path}" if checkpoint.path.exists()
                else "no checkpoint had been written yet")
        raise NonFiniteError(f"{error} at real step {learner.real_steps} (seed {seed}); {kept}") from error
    if config.checkpoint_every:
        loop["elapsed_wall"] = time.perf_counter() - started_wall
        loop["elapsed_cpu"] = time.process_time() - started_cpu
        checkpoint.save(state())
    return {"rows": rows, "summary": summarise(rows, config), "label": label, "seed": seed}


def summarise(rows: list[dict], config: MBPOConfig, threshold: float = 0.9) -> dict:
    """Steps (and seconds) to the first evaluation at ``threshold`` success; the final one."""
    hit = next((r for r in rows if r["eval_success"] >= threshold), None)
    last = rows[-1]
    return {"steps_to_threshold": None if hit is None else hit["step"],
            "wall_to_threshold": None if hit is None else hit["wall_s"],
            "cpu_to_threshold": None if hit is None else hit["cpu_s"],
            "final_success": last["eval_success"], "final_return": last["eval_return"],
            "steps": last["step"], "wall_s": last["wall_s"], "cpu_s": last["cpu_s"],
            "cpu_per_step": last["cpu_s"] / max(last["step"], 1), "threshold": threshold}
