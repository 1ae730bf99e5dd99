"""A task's own simulator put in the state that an observation describes: what the
simulator-as-model ablation needs (``world_models.SimulatorModel``), a perfect world
model that tells "is the learner the limit" apart from "is the learned model the limit"
(the report's comparisons with a perfect model, §3).

One ``place`` per task the package knows; the observation must say the whole state:

* the robot maze: position and velocity, in the observation's units (``RobotMaze.place``);
* Gymnasium's ``Pendulum-v1``: (cos θ, sin θ, θ') -> the state (θ, θ');
* MuJoCo's ``InvertedPendulum-v5``: (cart position, pole angle, their velocities) ->
  ``qpos``, ``qvel``.
"""

from __future__ import annotations

import numpy as np


def _robot_maze(env, obs) -> None:
    w = env.unwrapped.world
    speed = w.top_speed
    w.place(obs[0] * w.n_cols, obs[1] * w.n_rows, obs[2] * speed, obs[3] * speed)


def _pendulum(env, obs) -> None:
    env.unwrapped.state = np.array([np.arctan2(obs[1], obs[0]), obs[2]], dtype=np.float64)


def _inverted_pendulum(env, obs) -> None:
    env.unwrapped.set_state(np.asarray(obs[:2], dtype=np.float64), np.asarray(obs[2:], dtype=np.float64))


PLACERS = {"RobotMazeEnv": _robot_maze, "PendulumEnv": _pendulum,
           "InvertedPendulumEnv": _inverted_pendulum}


def placer_for(env):
    """The ``place(env, obs)`` of ``env``'s task; ``ValueError`` for a task without one."""
    name = type(env.unwrapped).__name__
    if name not in PLACERS:
        raise ValueError(f"world_model='simulator' needs to put the task's simulator in a given "
                         f"state; {name} has no such function here (known: {', '.join(PLACERS)}): "
                         "use the ensemble")
    return PLACERS[name]
