"""The package's Gymnasium environment ids, registered by ``import dyna_robot``.

Each id names its class by an entry-point string, so registering imports neither pymunk
nor torch: the robot's modules load when an env is first made. Any Gymnasium client,
including the worker processes of a vectorised env, can then make them by id::

    import dyna_robot, gymnasium as gym
    env = gym.make("DynaRobot/RobotMaze-Shaped-v0")

(or, without the import, ``gym.make("dyna_robot:DynaRobot/RobotMaze-Shaped-v0")``).
"""

from __future__ import annotations

import gymnasium as gym

GRID_ENTRY = "dyna_robot.worlds.gym_env:GridMazeEnv"
ROBOT_ENTRY = "dyna_robot.worlds.robot_env:RobotMazeEnv"
MAX_EPISODE_STEPS = 200  # the robot's trials, as the robot experiments cut them

# The world every robot experiment (MBPO, SAC, MPC, Dreamer from state) trains on:
# smooth shaping by the maze distance, undiscounted inside the shaping term, and noise on
# the command (``robot.config.RobotRunConfig``'s defaults; a test checks they agree).
SHAPED = dict(observation="state", shaping="smooth", gamma=1.0, action_noise=0.1)

ROBOT_IDS = {
    "DynaRobot/Robot-v0": dict(observation="state"),
    "DynaRobot/RobotPixels-v0": dict(observation="pixels"),
    "DynaRobot/RobotRandom-v0": dict(observation="state", p=0.8, action_noise=0.1),
    "DynaRobot/RobotPixelsRandom-v0": dict(observation="pixels", p=0.8, action_noise=0.1),
    "DynaRobot/RobotMaze-Shaped-v0": SHAPED,
}
GRID_ID = "DynaRobot/GridMaze-v0"


def register_all() -> None:
    """Register every id (idempotent: an id already registered is left as it is)."""
    if GRID_ID not in gym.registry:
        gym.register(id=GRID_ID, entry_point=GRID_ENTRY, max_episode_steps=10_000)
    for env_id, kwargs in ROBOT_IDS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point=ROBOT_ENTRY, max_episode_steps=MAX_EPISODE_STEPS,
                         kwargs=dict(kwargs))
