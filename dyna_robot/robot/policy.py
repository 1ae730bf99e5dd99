"""A trained robot agent (SAC, MBPO, MPC, Dreamer) as a policy object a user can keep,
score and take elsewhere, read from the run folder its training wrote.

    from dyna_robot.robot.policy import load
    policy = load("runs/mbpo-seed0")            # config and seed from the folder
    action, state = policy.predict(obs, deterministic=True)

``predict`` is Stable-Baselines3's: one observation or a batch (a leading axis), and
``(action, state)`` back, ``state`` what the policy carries from one step of a trial to
the next -- None for SAC and MBPO, whose actor looks at the observation alone; for MPC
(its warm-started search) and Dreamer (its filtered latent state) the arrays to pass back
with the next observation of the same trials. ``state=None`` starts every trial of the
batch afresh, ``episode_start`` (one bool per row) restarts some. The actions lie in
[-1, 1], the action space of ``policy.make_env()`` (a Gymnasium task's rescaled one).

The run folder is the one ``robot.driver.train_agent`` writes: ``config.json`` (settings,
seed, label, the agent's module) and ``checkpoint.pt``, data only (``store.data_state``:
reading it runs no code). ``save(folder)`` writes the same three files (with
``metrics.csv``), so a saved policy is a run folder again: ``load`` reads it, and
``train_further(folder, total_steps)`` trains it on to a larger budget (the one setting a
resume may change).
"""

from __future__ import annotations

import importlib
import json
from dataclasses import fields
from pathlib import Path

import numpy as np

from ..errors import DamagedFileError
from ..store.checkpoint import Checkpoint
from ..store.no_follow import replace_with
from ..store.output import run_folder_lock
from .driver import BASE_COLUMNS, load_saved, run_record, write_metrics

# the agents whose runs keep a checkpoint, by their run module; a folder written before
# config.json named its module is matched to the one whose settings its config has
AGENT_MODULES = ("dyna_robot.mbpo.run", "dyna_robot.mpc.run", "dyna_robot.dreamer.run")


def read_run_record(run_dir: str | Path) -> dict:
    """A run folder's ``config.json``; errors name the folder and what to do."""
    path = Path(run_dir) / "config.json"
    if not path.is_file():
        raise FileNotFoundError(f"{run_dir} has no config.json: not a run folder (give the "
                                "folder a robot agent's training wrote)")
    try:
        record = json.loads(path.read_text())
        record["config"], record["seed"]
    except (ValueError, KeyError, TypeError):
        raise DamagedFileError(f"{path} is not a run's config.json (no config and seed); "
                               "run the agent again into this folder") from None
    return record


def agent_module(record: dict, run_dir: str | Path):
    """The run module (``train``, ``build``, ``CONFIG``) of the agent that wrote a run."""
    name = record.get("run_module")
    if name is None:  # an older folder: the agent whose settings these are
        keys = set(record["config"])
        fitting = []
        for candidate in AGENT_MODULES:
            known = {f.name for f in fields(importlib.import_module(candidate).CONFIG)}
            if keys <= known:
                fitting.append((len(known - keys), candidate))
        if not fitting:
            raise ValueError(f"{run_dir}/config.json names no agent and its settings are none "
                             "of MBPO's, MPC's or Dreamer's")
        name = min(fitting)[1]
    module = importlib.import_module(name)
    if "build" not in vars(module):  # an agent module that builds parts has a checkpoint
        raise ValueError(f"{run_dir} is a run of {name}, which keeps no checkpoint to load a "
                         "policy from (the SB3 reference runs start over)")
    return module


def load(run_dir: str | Path, *, trust: bool | None = None) -> "Policy":
    """The policy of the run in ``run_dir`` (its last checkpoint), settings and seed from
    the folder; ``trust``: read a checkpoint pickled by an older version
    (``store.checkpoint``)."""
    record = read_run_record(run_dir)
    module = agent_module(record, run_dir)
    config = module.CONFIG.from_dict(record["config"])
    agent, saved = load_saved(run_dir, config, int(record["seed"]), module.build, trust=trust)
    return Policy(module.__name__, config, int(record["seed"]), agent, saved,
                  label=record.get("label", "agent"), run_dir=Path(run_dir))


def train_further(run_dir: str | Path, total_steps: int, *, progress: bool = True,
                  trust: bool | None = None) -> dict:
    """Train the run in ``run_dir`` on from its last checkpoint to ``total_steps`` real
    steps (at least its own budget); returns the agent's ``train`` result. The run
    continues as it was (same settings, seed and generators), so its metrics go on from
    its rows. It is not the run that a budget of ``total_steps`` from the start would
    have made: that run's trial at the old budget was not cut there, nor measured. A run
    that ended early on its stop rule (``stop_return``) stops again at once: the rule
    still holds of its rows."""
    record = read_run_record(run_dir)
    module = agent_module(record, run_dir)
    config = module.CONFIG.from_dict(record["config"])
    if int(total_steps) < config.total_steps:
        raise ValueError(f"total_steps={total_steps} is below the run's own {config.total_steps}: "
                         "a run can be trained further, not cut back")
    # DEVIATION (our choice, the report's runs are never extended): the run goes on from its
    # last checkpoint with its generators, the one setting changed its budget
    longer = module.CONFIG.from_dict({**record["config"], "total_steps": int(total_steps)})
    return module.train(longer, int(record["seed"]), run_dir, resume=True, progress=progress,
                        label=record.get("label", "agent"), trust=trust)


class Policy:
    """A trained agent's evaluation policy (see the module's docstring). ``learner``,
    ``model`` and ``config`` are the agent's own parts and settings."""

    def __init__(self, run_module: str, config, seed: int, agent, saved: dict, *,
                 label: str = "agent", run_dir: Path | None = None):
        self.run_module, self.config, self.seed, self.label = run_module, config, seed, label
        self.run_dir = run_dir
        self.agent = agent
        self.learner, self.model = agent.learner, agent.model
        self._saved = saved  # the rest of the run's state (world, generators, rows), for save
        env = config.make_env()
        self.observation_space, self.action_space = env.observation_space, env.action_space
        env.close()

    def make_env(self, render_mode: str | None = None):
        """The world this policy was trained in (a robot maze of its settings, or its
        Gymnasium task with actions rescaled to [-1, 1]); ``render_mode="rgb_array"``
        for pictures."""
        if render_mode is None:
            return self.config.make_env()
        if self.config.env_id is None:
            from ..worlds.robot_env import RobotMazeEnv

            return RobotMazeEnv(**self.config.env_settings(), render_mode=render_mode)
        import dataclasses

        kwargs = {**self.config.env_kwargs, "render_mode": render_mode}
        return dataclasses.replace(self.config, env_kwargs=kwargs).make_env()

    @property
    def steps(self) -> int:
        """Real steps the agent learned from."""
        return int(self.learner.real_steps)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """The action for one observation, or for each row of a batch, and the state to pass
        back with the next (SB3's ``predict``). ``deterministic``: the evaluation policy
        (the actor's mean action, Dreamer's mode from the posterior's mode), as every
        evaluation of the package; False draws as in training, from the learner's
        generator. MPC's action is a search either way (it has no other policy)."""
        obs = np.asarray(observation)
        shape = tuple(self.observation_space.shape)
        if obs.shape[-len(shape):] != shape or obs.ndim not in (len(shape), len(shape) + 1):
            raise ValueError(f"predict takes one observation of shape {shape} or a batch of "
                             f"shape (n, {', '.join(map(str, shape))}), got {obs.shape}")
        single = obs.ndim == len(shape)
        batch = obs[None] if single else obs
        n = len(batch)
        starting = (np.zeros(n, dtype=bool) if episode_start is None
                    else np.broadcast_to(np.asarray(episode_start, dtype=bool).reshape(-1), (n,)))
        kind = self.run_module.rsplit(".", 2)[-2]
        # DEVIATION (our choice): MPC has no policy but its search, so ``deterministic``
        # changes nothing there; its search draws candidates from the learner's generator
        # as every MPC evaluation does
        if kind == "mpc":
            action, state = self._plan(batch, state, starting)
        elif kind == "dreamer":
            action, state = self._filtered(batch, state, starting, deterministic)
        else:  # SAC and MBPO: the actor sees the observation alone
            action = (self.learner.mean_action(batch) if deterministic
                      else self.learner.act(np.arange(1), batch))
            state = None
        action = np.asarray(action)
        return (action[0] if single else action), state

    def _plan(self, batch, state, starting):
        """MPC: one search per row, warm-started from ``state`` (CEM's per-row mean and
        spread) where a trial goes on, afresh where it starts."""
        import torch

        planner, n = self.learner.planner, len(batch)
        self.learner.new_trials(n)  # fresh searches; then the going-on rows take their own
        carried = state is not None and planner.keeps_plan
        if carried:
            mean, std = (torch.as_tensor(np.asarray(v), dtype=planner.mean.dtype,
                                         device=planner.mean.device) for v in state)
            if mean.shape != planner.mean.shape:
                raise ValueError(f"state is for {len(mean)} trials, the batch has {n} rows")
            keep = torch.as_tensor(~starting, device=mean.device)
            planner.mean[keep], planner.std[keep] = mean[keep], std[keep]
        action = self.learner.mean_action(batch, trials=list(range(n)))
        if not planner.keeps_plan:
            return action, None  # random shooting keeps nothing between steps
        return action, (planner.mean.cpu().numpy().copy(), planner.std.cpu().numpy().copy())

    def _filtered(self, batch, state, starting, deterministic):
        """Dreamer: the latent state filtered from the trial's observations so far (zero
        where a trial starts), then the action from it."""
        import torch

        learner, n = self.learner, len(batch)
        learner.set_trial_memory(None, None, n)
        if state is not None:
            fresh_latent, fresh_action = learner.trial_memory()
            latent, action = (torch.as_tensor(np.asarray(v), dtype=torch.float32,
                                              device=learner.device) for v in state)
            if latent.shape != fresh_latent.shape:
                raise ValueError(f"state is for {len(latent)} trials, the batch has {n} rows")
            keep = torch.as_tensor(~starting, device=latent.device)[:, None]
            learner.set_trial_memory(torch.where(keep, latent, fresh_latent),
                                     torch.where(keep, action, fresh_action))
        action = learner.mean_action(batch) if deterministic else learner._real_act(batch)
        latent, last = learner.trial_memory()
        return action, (latent.cpu().numpy().copy(), last.cpu().numpy().copy())

    def save(self, folder: str | Path) -> Path:
        """Write this policy as a run folder (``config.json``, ``checkpoint.pt``, data
        only, and ``metrics.csv``) that ``load`` and ``train_further`` read; refused where
        ``folder`` holds a run already."""
        out = Path(folder)
        out.mkdir(parents=True, exist_ok=True)
        with run_folder_lock(out):
            if (out / "checkpoint.pt").exists() or (out / "checkpoint.pt").is_symlink():
                raise FileExistsError(f"{out} holds a run already (checkpoint.pt); save into an "
                                      "empty folder")
            identity = {"config": self.config.to_dict(), "seed": self.seed}
            state = {"learner": self.learner.state_dict(), "model": self.model.state_dict(),
                     **{k: self._saved[k] for k in ("world", "rng", "loop", "rows")}}
            Checkpoint(out / "checkpoint.pt", identity).save(state)
            write_metrics(out / "metrics.csv", BASE_COLUMNS + tuple(self.agent.columns),
                          list(self._saved["rows"]))
            record = run_record(identity, self.label, self.config)
            replace_with(out / "config.json", json.dumps(record, indent=2).encode())
        return out

    def __repr__(self) -> str:
        return (f"Policy({self.run_module.rsplit('.', 2)[-2]}, seed {self.seed}, {self.steps} "
                f"real steps{f', from {self.run_dir}' if self.run_dir else ''})")
