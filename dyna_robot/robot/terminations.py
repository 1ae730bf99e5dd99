"""Termination functions for hypothetical experience: when does a branch of the world
model end?

A learned model predicts the next state and the reward; whether the episode ends there
is known from the task and given, as in MBPO (its ``static_fns``) and PETS. A wrong answer
is not harmless: a branch that ends too early teaches the learner that a state is final,
one that runs on past the end bootstraps from states the world never reaches. So the
config names the function (``RobotRunConfig.termination``), and a Gymnasium task without
one of these known rules must say "none" on purpose.

Each function takes observations (numpy or torch, any leading shape) and returns a bool
array of the leading shape: True where that state ends the episode.

A task with a rule of its own passes it as a function of the next observation,
``termination=fn`` (``as_termination``); a named rule is checked against the env it is
used with (``termination_for``), so InvertedPendulum's rule on another task is refused
rather than applied to numbers that mean something else.
"""

from __future__ import annotations

import numpy as np

TERMINATIONS = ("auto", "none", "maze_goal", "pole_angle")
POLE_ANGLE_LIMIT = 0.2  # radians: InvertedPendulum-v5 ends when |angle| > 0.2


def _torch_or_numpy(obs):
    import torch  # the planners pass tensors

    if isinstance(obs, torch.Tensor):
        return obs, torch
    return np.asarray(obs), np


def never(obs):
    """Pendulum and every task without terminal states: a branch runs its full length."""
    obs, xp = _torch_or_numpy(obs)
    return xp.zeros(obs.shape[:-1], dtype=bool) if xp is np else xp.zeros(obs.shape[:-1], dtype=xp.bool)


def pole_angle(obs):
    """Gymnasium's InvertedPendulum-v5: observation (cart position, pole angle, velocities);
    the episode ends when the pole leans more than 0.2 rad or a value is not finite."""
    obs, xp = _torch_or_numpy(obs)
    angle = obs[..., 1]
    finite = xp.isfinite(obs).all(-1) if xp is np else xp.isfinite(obs).all(dim=-1)
    return (xp.abs(angle) > POLE_ANGLE_LIMIT) | ~finite


def maze_goal(n_rows: int, n_cols: int, goal: tuple[int, int]):
    """The robot maze: the episode ends when the robot's centre is in G's cell
    (observation: x / columns, y / rows, velocities)."""
    def ended(obs):
        obs, xp = _torch_or_numpy(obs)
        row = xp.floor(obs[..., 1] * n_rows)
        col = xp.floor(obs[..., 0] * n_cols)
        return (row == goal[0]) & (col == goal[1])
    return ended


# how config.json records a termination function: by its qualified name, since a file
# cannot hold the function itself (``RobotRunConfig.to_dict``). DEVIATION (our choice,
# no reference has one): the name is not imported back -- importing a name read from a
# file would run code from it -- so reading the config needs the function given again
RECORDED = "function "


def recorded_name(fn) -> str:
    """The name a termination function is recorded by: "function module.qualname"."""
    module = getattr(fn, "__module__", None) or "?"
    return f"{RECORDED}{module}.{getattr(fn, '__qualname__', type(fn).__qualname__)}"


def is_recorded(value) -> bool:
    """Whether ``value`` is a termination function's record (read back from a file)."""
    return isinstance(value, str) and value.startswith(RECORDED)


def check_termination(name: str, value) -> None:
    """The config's rule: one of the named rules, or a callable; a recorded function
    (read from a config.json) must be given again."""
    if callable(value) or (isinstance(value, str) and value in TERMINATIONS):
        return
    if is_recorded(value):
        raise ValueError(f"{name} was the {value[len(RECORDED):]!r} function, which a "
                         f"config file cannot hold: pass it again, e.g. "
                         f"Config.from_dict(values, {name}=that_function)")
    listed = ", ".join(repr(t) for t in TERMINATIONS)
    raise ValueError(f"{name} must be one of {listed} or a function "
                     f"fn(next_obs) -> bool array, got {value!r}")


def as_termination(fn, env):
    """A user's termination function as the agents call it.

    ``fn(next_obs)`` receives a numpy float array of observations of any leading shape
    (..., obs_dim) and returns one bool per observation (shape ...). It is given numpy
    arrays always, also where the caller holds torch tensors (MPC's planner: the tensor
    is copied to numpy and the answer back to the tensor's device), so one function
    written with numpy serves every agent. Checked once on a zero observation of
    ``env``'s shape: a function that fails or answers in the wrong shape is refused
    when the run is built, naming it."""
    def ended(obs):
        import torch

        if isinstance(obs, torch.Tensor):
            answer = _answer(fn, obs.detach().cpu().numpy().astype(np.float64))
            return torch.as_tensor(answer, device=obs.device)
        return _answer(fn, np.asarray(obs, dtype=np.float64))

    probe = np.zeros((1,) + tuple(env.observation_space.shape))
    try:
        ended(probe)
    except ValueError:
        raise
    except Exception as error:
        raise ValueError(f"termination function {recorded_name(fn)[len(RECORDED):]} fails on "
                         f"a batch of {_task(env)}'s observations (shape {probe.shape}): "
                         f"{type(error).__name__}: {error}") from error
    return ended


def _answer(fn, obs: np.ndarray) -> np.ndarray:
    answer = np.asarray(fn(obs), dtype=bool)
    if answer.shape != obs.shape[:-1]:
        raise ValueError(f"termination function {recorded_name(fn)[len(RECORDED):]} returned "
                         f"shape {answer.shape} for observations of shape {obs.shape}; it "
                         f"must return one bool per observation, shape {obs.shape[:-1]}")
    return answer


def _task(env) -> str:
    return env.spec.id if env.spec is not None else type(env.unwrapped).__name__


def termination_for(name, env):
    """The termination function ``name`` for ``env`` ("auto": the maze's goal for the
    robot maze; a Gymnasium task must name its rule, or give a function,
    ``as_termination``). A named rule meant for another kind of task is refused
    (``ValueError`` naming the rule and the env): "pole_angle" needs InvertedPendulum's
    observation of 4 numbers, "maze_goal" the robot maze, and the robot maze, which
    ends at G, refuses "none"."""
    from ..worlds.robot_env import maze_world  # (imported already where the env is the maze)

    world = maze_world(env)
    maze = None if world is None else world.maze
    if callable(name):
        return as_termination(name, env)
    if name == "auto":
        if maze is None:
            raise ValueError(f"termination='auto' knows only the robot maze; for "
                             f"{env.spec.id if env.spec else env} name the rule: one of "
                             f"{TERMINATIONS[1:]} ('none' where the task never ends early)")
        name = "maze_goal"
    if name == "none":
        if maze is not None:
            raise ValueError("termination='none' on the robot maze would run its branches on "
                             "past G, where its trials end: use 'auto' (its goal cell)")
        return never
    if name == "pole_angle":
        if maze is not None or tuple(env.observation_space.shape) != (4,):
            raise ValueError(f"termination='pole_angle' is InvertedPendulum's rule (an "
                             f"observation of 4 numbers, the pole angle second); "
                             f"{_task(env)} observes {env.observation_space.shape}: give its "
                             f"own rule as a function fn(next_obs), or 'none' where it never "
                             f"ends early")
        return pole_angle
    if name == "maze_goal":
        if maze is None:
            raise ValueError("termination='maze_goal' needs the robot maze")
        return maze_goal(*maze.shape, maze.goal)
    raise ValueError(f"termination must be one of {TERMINATIONS}, got {name!r}")
