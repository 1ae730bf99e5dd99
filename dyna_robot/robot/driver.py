"""One run of a robot agent (MBPO, SAC, MPC, Dreamer): the Dyna loop trial by trial, with
evaluation, metrics, checkpoints and a guard against non-finite numbers.

``train_agent`` calls ``dyna.run_dyna`` -- the very loop the lookup-table agent of report
§3 runs -- once per trial, with the agent's three parts (``Agent``). Between trials, where
nothing is in flight, it evaluates the policy, streams a row of metrics to
``metrics.csv``, and saves a checkpoint (``store.checkpoint``: networks, optimisers,
buffers, generator states, counters). ``resume=True`` continues from the checkpoint: the
interrupted trial is run again from its start, so no real transition is lost or doubled
and the run ends at the same step count, and ``metrics.csv`` is written again from the
checkpoint's rows (each row is on disk before the checkpoint that counts it). A resume
may raise ``total_steps`` (and nothing else): a finished run is then trained further, from
its last checkpoint to the new budget. One run writes into a folder at a time:
``train_agent`` holds the folder's lock.

Every random draw of a run comes from one of the independent streams of its seed
(``seeding.spawn_streams(seed, STREAMS)``): the loop's own generator, the world's noise,
the evaluation episodes' seeds, and each part's weights, sampling and minibatches.
"""

from __future__ import annotations

import csv
import io
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from ..dyna import run_dyna
from ..errors import DamagedFileError, NonFiniteError
from ..store.checkpoint import Checkpoint
from ..store.no_follow import naming, open_existing, replace_with
from ..store.output import run_folder_lock
from ..provenance import machine
from ..seeding import integer_seeds, numpy_generator, spawn_streams
from ..worlds.maze import spread_cells
from .parts import EvaluatedPolicy, RobotLearner, RobotModel
from .trials import play_one_by_one, play_side_by_side
from .world import RobotWorld

# The named random streams of one robot run, spawned in this order from its seed (a new
# stream goes at the end, so the others keep their numbers).
STREAMS = ("loop", "world", "evaluation", "learner_init", "learner_act", "learner_batches",
           "model_init", "model_sample", "model_data", "simulator")
BASE_COLUMNS = ("step", "trials", "updates", "wall_s", "cpu_s", "eval_success", "eval_return",
                "eval_steps", "train_success", "train_return")


@dataclass
class Agent:
    """An agent as the loop sees it: its world, world model and learner, how many
    hypothetical experiences follow each real step, and how long they are."""

    world: RobotWorld
    model: RobotModel
    learner: RobotLearner
    n_hypothetical: int
    rollout_length: Callable[[int], int]  # real steps so far -> k
    metrics: Callable[[], dict]  # the agent's own columns of a metrics row
    columns: tuple  # their names


def evaluate(learner: EvaluatedPolicy, config, episode_seeds: list[int], details: bool = False) -> dict:
    """One trial per seed with the policy's mean action; the seeds are the run's own,
    the same at every evaluation, so every evaluation of a run meets the same noise.
    With ``config.eval_starts="spread"`` trial i starts at ``spread_cells(maze, n)[i]``
    (n the number of seeds), else where the world starts it (``config.start``, drawn
    from the trial's seed). The trials are played by ``robot.trials``: side by side for
    a policy that plays them so (``EvaluatedPolicy.side_by_side``: MPC), else one by one.

    Mean return for any task; the success rate where the env reports
    ``info["is_success"]`` (the robot maze), NaN where it does not (Pendulum). With
    ``details`` (the robot maze, one by one) also ``trials``: each trial's record, where
    and how it ended (``robot.trial_record``)."""
    starts = evaluation_starts(config, len(episode_seeds))
    if learner.side_by_side:
        if details:
            raise ValueError("a side-by-side evaluation (MPC) keeps no trial details")
        trials = play_side_by_side(learner, config, episode_seeds, starts)
    else:
        trials = play_one_by_one(learner, config, episode_seeds, starts, details=details)
    out = {"eval_success": float(np.mean([t["success"] for t in trials])),
           "eval_return": float(np.mean([t["return"] for t in trials])),
           "eval_steps": float(np.mean([t["steps"] for t in trials]))}
    return {**out, "trials": trials} if details else out


def evaluation_starts(config, n: int) -> list:
    """The reset options of an evaluation's n trials: the spread start cells, or None
    (the world's own start) for each."""
    if config.eval_starts != "spread":
        return [None] * n
    env = config.make_env()
    maze = env.unwrapped.world.maze
    env.close()
    return [{"cell": cell} for cell in spread_cells(maze, n)]


def progress_line(who: str, rows: list[dict], total_steps: int) -> str:
    """The line printed at each evaluation: the step, the evaluation's success (where the
    task reports one: the robot maze) and return, the updates, the seconds so far and an
    estimate of the seconds left, at the pace of the steps since the previous evaluation
    (a run's first steps act at random and learn nothing, so its overall pace would
    promise too early an end)."""
    row = rows[-1]
    parts = [f"[{who}] step {row['step']}/{total_steps}"]
    if not np.isnan(row["eval_success"]):
        parts.append(f"eval success {row['eval_success']:.1f}")
    parts += [f"return {row['eval_return']:.2f}", f"updates {row['updates']}", f"{row['wall_s']:.0f} s"]
    if len(rows) > 1 and rows[-2]["step"] < row["step"] < total_steps:
        pace = (row["wall_s"] - rows[-2]["wall_s"]) / (row["step"] - rows[-2]["step"])
        parts.append(f"about {pace * (total_steps - row['step']):.0f} s left")
    return "  ".join(parts)


def read_metrics(path: str | Path) -> list[dict]:
    """A run's ``metrics.csv`` back as rows of numbers (empty cells and "nan" as NaN);
    ``DamagedFileError`` naming the file and line where a cell is not a number."""
    path = Path(path)
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        rows = []
        for line, raw in enumerate(reader, start=2):
            try:
                rows.append({k: float(v) if v not in ("", None) else float("nan") for k, v in raw.items()})
            except (TypeError, ValueError):
                raise DamagedFileError(f"{path}, line {line}: a cell is not a number; run the "
                                       "experiment again without --resume") from None
    return rows


def write_metrics(path: Path, columns, rows: list[dict]) -> None:
    """Write the metrics file afresh: the header and ``rows``, whole or not at all. A
    resumed run writes the rows its checkpoint counts, so the file holds each of them
    once, whatever became of it (deleted, cut short, rows written after the checkpoint)."""
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    writer.writerow(columns)
    writer.writerows([row[c] for c in columns] for row in rows)
    replace_with(path, text.getvalue().encode())


def append_line(path: Path, text: str) -> None:
    """Append ``text`` to ``path`` (never through a planted link: ``store.no_follow``),
    on disk before this returns: the checkpoint saved next counts it, so it must not be
    lost in a crash that keeps the checkpoint."""
    fd = open_existing(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT)
    with naming(path), os.fdopen(fd, "w", newline="") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())


def keep_lines(path: Path, n_lines: int) -> None:
    """Cut a file back to its first ``n_lines`` lines (nothing if it does not exist)."""
    if not path.exists():
        return
    with open(path, newline="") as f:  # keep the line endings as they are
        lines = f.read().splitlines(keepends=True)
    replace_with(path, "".join(lines[:n_lines]).encode())


def machines_of(config_path: Path, resumed: bool) -> list[dict]:
    """The machines a run was computed on (``provenance.machine``: versions and CPU),
    oldest first: this one for a fresh run; a resumed run keeps those of its
    ``config.json`` and adds this one where it differs, so a run continued elsewhere
    says so (its numbers then mix two machines' round-off)."""
    here = machine()
    if not resumed:
        return [here]
    try:
        before = json.loads(config_path.read_text()).get("machines", [])
    except (OSError, ValueError, AttributeError):
        before = []  # an older record (no machines) or none: only this one is known
    before = [m for m in before if isinstance(m, dict)] if isinstance(before, list) else []
    return before if here in before else before + [here]


def _same_run(config_type):
    """Checkpoint identities match when they name the same seed and settings; a setting
    added to the config after the checkpoint was written takes its default first, which
    is the behaviour the run had (new settings default to the old behaviour).

    ``total_steps`` may grow: a run resumed with a larger budget continues from where its
    checkpoint stopped (a finished run is trained further). It may not shrink: the rows
    and the state already saved would be past the new end."""
    def same(saved: dict | None, mine: dict) -> bool:
        if saved is None:
            return False
        try:
            then = config_type.read_back(saved["config"])
        except (TypeError, ValueError):
            return False
        now = dict(mine["config"])
        if then.get("total_steps", 0) <= now.get("total_steps", 0):
            now["total_steps"] = then.get("total_steps")  # the one setting that may change
        return {"config": then, "seed": saved["seed"]} == {"config": now, "seed": mine["seed"]}
    return same


def train_agent(config, seed: int, out_dir: str | Path, build: Callable[[object, dict], Agent], *,
                resume: bool = False, progress: bool = True, label: str = "agent",
                trust: bool | None = None) -> dict:
    """Run ``build(config, streams)``'s agent to ``config.total_steps`` real steps (or
    until ``config.solved``); return the metrics rows and a summary.

    Writes ``config.json`` (the settings, the seed, the label and the ``machines`` the
    run was computed on: ``machines_of``), ``metrics.csv`` and ``checkpoint.pt`` into
    ``out_dir``, holding the folder's lock (``store.output.run_folder_lock``) the whole
    time: a second writer of the same folder is refused, naming the first. A non-finite
    loss or prediction stops the run with ``NonFiniteError``; the last good checkpoint is left as
    it was. ``config`` is a ``robot.config.RobotRunConfig``; ``trust``: resume from a
    checkpoint pickled by an older version (``store.checkpoint``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if config.device.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"device={config.device!r} (--device) was asked for, but torch sees "
                         "no GPU here; use --device cpu")
    with run_folder_lock(out):
        return _train_locked(config, seed, out, build, resume=resume, progress=progress,
                             label=label, trust=trust)


def _train_locked(config, seed: int, out: Path, build, *, resume: bool, progress: bool,
                  label: str, trust: bool | None) -> dict:
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    streams = spawn_streams(seed, STREAMS)
    agent = build(config, streams)
    world, model, learner = agent.world, agent.model, agent.learner
    columns = BASE_COLUMNS + tuple(agent.columns)
    rng = numpy_generator(streams["loop"])  # the loop's own generator (the parts have theirs)
    episode_seeds = integer_seeds(streams["evaluation"], config.eval_episodes)
    identity = {"config": config.to_dict(), "seed": seed}
    checkpoint = Checkpoint(out / "checkpoint.pt", identity, same=_same_run(type(config)),
                            trust=trust)
    metrics_path = out / "metrics.csv"
    trials_path = out / "trials.jsonl"  # with config.log_trials: each evaluation's trials
    rows: list[dict] = []
    loop = {"next_eval": 0, "next_checkpoint": config.checkpoint_every, "elapsed_wall": 0.0,
            "elapsed_cpu": 0.0, "trials": 0}
    saved = checkpoint.load() if resume else None
    if saved is not None:
        try:  # a checkpoint of this run's identity whose state lacks a part or has a wrong one
            learner.load_state_dict(saved["learner"])
            model.load_state_dict(saved["model"])
            world.load_state_dict(saved["world"])
            rng.bit_generator.state = saved["rng"]
            loop, rows = saved["loop"], list(saved["rows"])
            missing = {"next_eval", "next_checkpoint", "elapsed_wall", "elapsed_cpu"} - set(loop)
            if missing:
                raise KeyError(", ".join(sorted(missing)))
        except (KeyError, IndexError, TypeError, ValueError, RuntimeError) as err:
            raise checkpoint.unreadable(err) from err
        if config.log_trials:
            keep_lines(trials_path, len(rows))
    elif config.log_trials:
        replace_with(trials_path, b"")
    # the file's rows are the checkpoint's, each once (none for a fresh start)
    write_metrics(metrics_path, columns, rows)
    record = {**run_record(identity, label, config),
              "machines": machines_of(out / "config.json", resumed=saved is not None)}
    replace_with(out / "config.json", json.dumps(record, indent=2).encode())
    started_wall = time.perf_counter() - loop["elapsed_wall"]
    started_cpu = time.process_time() - loop["elapsed_cpu"]

    def state() -> dict:
        return {"learner": learner.state_dict(), "model": model.state_dict(),
                "world": world.state_dict(), "rng": rng.bit_generator.state, "loop": dict(loop),
                "rows": list(rows)}

    def record() -> None:
        measured = evaluate(learner, config, episode_seeds, details=config.log_trials)
        if config.log_trials:  # one line per evaluation, beside metrics.csv's row
            line = json.dumps({"step": learner.real_steps, "trials": measured.pop("trials")})
            append_line(trials_path, line + "\n")
        row = {"step": learner.real_steps, "trials": loop["trials"], "updates": learner.updates,
               "wall_s": time.perf_counter() - started_wall, "cpu_s": time.process_time() - started_cpu,
               **measured}
        recent = world.finished[-10:]
        row["train_success"] = float(np.mean([f[1] for f in recent])) if recent else float("nan")
        row["train_return"] = float(np.mean([f[0] for f in recent])) if recent else float("nan")
        row.update(agent.metrics())
        rows.append(row)
        text = io.StringIO(newline="")
        csv.writer(text).writerow([row[c] for c in columns])
        append_line(metrics_path, text.getvalue())  # on disk before a checkpoint counts it
        if progress:
            print(progress_line(f"{label} seed {seed}", rows, config.total_steps),
                  file=sys.stderr, flush=True)

    def save() -> None:
        loop["elapsed_wall"] = time.perf_counter() - started_wall
        loop["elapsed_cpu"] = time.process_time() - started_cpu
        checkpoint.save(state())

    try:
        while True:
            if learner.real_steps >= loop["next_eval"]:
                record()
                loop["next_eval"] = learner.real_steps + config.eval_every
            if config.checkpoint_every and learner.real_steps >= loop["next_checkpoint"]:
                save()
                loop["next_checkpoint"] = learner.real_steps + config.checkpoint_every
            if learner.real_steps >= config.total_steps or config.solved(rows):
                break
            # one trial of the report's loop (§1) with the agent's parts
            limit = min(config.max_episode_steps, config.total_steps - learner.real_steps)
            learner.new_trial()
            run_dyna(world, model, learner, n_trials=1, rng=rng, n_hypothetical=agent.n_hypothetical,
                     max_steps_per_trial=limit, skip_idle_planning=False,
                     rollout_length=agent.rollout_length(learner.real_steps))
            loop["trials"] += 1
            if learner.real_steps >= config.total_steps and learner.real_steps < loop["next_eval"]:
                loop["next_eval"] = learner.real_steps  # always measure the end
    except NonFiniteError as error:
        kept = (f"the last good checkpoint is kept at {checkpoint.path}" if checkpoint.path.exists()
                else "no checkpoint had been written yet")
        raise NonFiniteError(f"{error} at real step {learner.real_steps} (seed {seed}); {kept}") from error
    if config.checkpoint_every:
        save()
    return {"rows": rows, "summary": summarise(rows), "label": label, "seed": seed}


def run_record(identity: dict, label: str, config) -> dict:
    """What a run folder's ``config.json`` holds: the run's identity (settings and seed),
    its label, and the module of the agent that ran it (``run_module``), so that
    ``robot.policy.load`` can rebuild the agent from the folder alone."""
    record = {**identity, "label": label}
    if config.RUN_MODULE:  # (the base RobotRunConfig names none)
        record["run_module"] = config.RUN_MODULE
    return record


def load_saved(run_dir: str | Path, config, seed: int, build: Callable[[object, dict], Agent], *,
               trust: bool | None = None) -> tuple[Agent, dict]:
    """The agent of a run, its learner and world model restored from the run's checkpoint,
    and the whole saved state (world, generators, counters and rows too). The checkpoint
    must be this run's (``config`` and ``seed``, a larger ``total_steps`` allowed): another
    run's is refused before its state is read."""
    identity = {"config": config.to_dict(), "seed": seed}
    saved = Checkpoint(Path(run_dir) / "checkpoint.pt", identity, same=_same_run(type(config)),
                       trust=trust).load()
    if saved is None:
        raise FileNotFoundError(f"no checkpoint.pt in {run_dir}: the run kept none (checkpoint_every=0, "
                                "or a committed run folder, which holds only config.json and "
                                "metrics.csv); run it again to make one")
    agent = build(config, spawn_streams(seed, STREAMS))
    agent.learner.load_state_dict(saved["learner"])
    agent.model.load_state_dict(saved["model"])
    return agent, saved


def load_parts(run_dir: str | Path, config, seed: int, build: Callable[[object, dict], Agent], *,
               trust: bool | None = None) -> Agent:
    """The agent of a finished run, its learner and world model restored from the run's
    checkpoint (for experiments that study a trained model); see ``load_saved``."""
    return load_saved(run_dir, config, seed, build, trust=trust)[0]


def summarise(rows: list[dict], threshold: float = 0.9) -> dict:
    """Steps (and seconds) to the first evaluation at ``threshold`` success; the final one."""
    hit = next((r for r in rows if r["eval_success"] >= threshold), None)
    last = rows[-1]
    return {"steps_to_threshold": None if hit is None else hit["step"],
            "wall_to_threshold": None if hit is None else hit["wall_s"],
            "cpu_to_threshold": None if hit is None else hit["cpu_s"],
            "final_success": last["eval_success"], "final_return": last["eval_return"],
            "steps": last["step"], "wall_s": last["wall_s"], "cpu_s": last["cpu_s"],
            "cpu_per_step": last["cpu_s"] / max(last["step"], 1), "threshold": threshold}
