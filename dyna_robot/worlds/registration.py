"""The package's Gymnasium environment ids, registered by ``import dyna_robot``.

Each id names its class by an entry-point string, so registering imports neither pymunk
nor torch: the robot's modules load when an env is first made. Any Gymnasium client,
including the worker processes of a vectorised env, can then make them by id::

    import dyna_robot, gymnasium as gym
    env = gym.make("DynaRobot/RobotMaze-Shaped-v0")

(or, without the import, ``gym.make("dyna_robot:DynaRobot/RobotMaze-Shaped-v0")``).

The robot experiments' protocol by name: ``DynaRobot/RobotMaze-Train-v0`` is the world
every robot experiment (MBPO, SAC, MPC, Dreamer from state) trains in -- the shaped world
with random starts: each reset puts the robot, at rest, at the centre of a cell drawn
uniformly (from the seeded generator of ``reset(seed=...)``) among the 46 cells that are
neither obstacles nor G. ``reset(options={"cell": (row, col)})`` starts it at that cell
instead (row 0 at the top of the Fig. 2 map, G at (0, 8), S at (2, 0)). The experiments
evaluate from 20 fixed cells, ``worlds.maze.spread_cells(maze, 20)``::

    (0, 1) (0, 3) (0, 5) (1, 1) (1, 4) (1, 6) (2, 0) (2, 4) (2, 6) (3, 0)
    (3, 4) (3, 6) (3, 8) (4, 2) (4, 4) (4, 7) (5, 0) (5, 3) (5, 5) (5, 7)

and ``robot.scoring.evaluate(policy)`` scores any policy with SB3's ``predict`` on them
exactly as the experiments score their own runs.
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

# ... and as the robot experiments train in it: a random start at every reset
# (``robot.evaluation_protocol.ROBOT_PROTOCOL``'s start="random"; a test checks they agree).
# DEVIATION (our choice, the robot evaluation protocol; every trial of the report starts
# at S): see ``RobotRunConfig.start``
TRAIN = dict(SHAPED, start="random")
TRAIN_ID = "DynaRobot/RobotMaze-Train-v0"

ROBOT_IDS = {
    "DynaRobot/Robot-v0": dict(observation="state"),
    "DynaRobot/RobotPixels-v0": dict(observation="pixels"),
    "DynaRobot/RobotRandom-v0": dict(observation="state", p=0.8, action_noise=0.1),
    "DynaRobot/RobotPixelsRandom-v0": dict(observation="pixels", p=0.8, action_noise=0.1),
    "DynaRobot/RobotMaze-Shaped-v0": SHAPED,
    TRAIN_ID: TRAIN,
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
