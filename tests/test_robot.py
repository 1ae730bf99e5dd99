"""The continuous robot world (issue 6 groundwork): walls hold, runs repeat, rewards."""

import numpy as np
import pytest

from dyna_robot.worlds import dyna_maze, shortest_path
from dyna_robot.worlds.robot import RADIUS, RobotMaze

MAZE = dyna_maze()


def inside_free_space(world):
    x, y = world.body.position
    n_rows, n_cols = world.maze.shape
    if not (0 < x < n_cols and 0 < y < n_rows):
        return False
    row, col = int(y), int(x)
    return not world.maze.obstacles[row, col]


@pytest.mark.parametrize("direction", [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, -1)])
def test_no_sustained_push_passes_through_a_wall(direction):
    world = RobotMaze(seed=0)
    for row, col in zip(*np.nonzero(~MAZE.obstacles)):
        world.reset(cell=(row, col))
        for _ in range(60):
            world.step(direction)
            assert inside_free_space(world), (row, col, direction, world.body.position)
        x, y = world.body.position
        assert RADIUS - 0.05 <= x <= MAZE.shape[1] - RADIUS + 0.05
        assert RADIUS - 0.05 <= y <= MAZE.shape[0] - RADIUS + 0.05


def test_same_seed_and_actions_give_the_same_trajectory_after_a_reset():
    actions = np.random.default_rng(1).uniform(-1, 1, (120, 2))
    a = RobotMaze(p=0.7, action_noise=0.2, seed=3)
    for act in actions[:50]:  # some steps before the reset must not matter
        a.step(act)
    a.reset(seed=5)
    b = RobotMaze(p=0.7, action_noise=0.2, seed=99)
    b.reset(seed=5)
    for act in actions:
        sa, ra, ta, _ = a.step(act)
        sb, rb, tb, _ = b.step(act)
        np.testing.assert_array_equal(sa, sb)
        assert ra == rb and ta == tb


def test_pushing_into_a_wall_is_a_bump_and_free_motion_is_not():
    world = RobotMaze(seed=0, bump_reward=-0.5)
    _, r, _, info = world.step((0, 1))  # S is (2, 0): down is free
    assert not info["bumped"] and r == 0.0
    world.reset()
    for _ in range(5):
        _, r, _, info = world.step((-1, 0))  # the left border
    assert info["bumped"] and r == -0.5


def drive_along(world, cells, max_steps=400):
    """A scripted controller: head for the centre of each cell of a route in turn."""
    total, steps = 0.0, 0
    for row, col in cells[1:]:
        for _ in range(max_steps):
            x, y = world.body.position
            error = np.array([col + 0.5 - x, row + 0.5 - y])
            if np.linalg.norm(error) < 0.15:
                break
            _, r, terminated, info = world.step(np.clip(2.0 * error, -1, 1))
            total, steps = total + r, steps + 1
            if terminated:
                return total, steps, info
    return total, steps, None


def test_the_shortest_route_reaches_the_goal_and_ends_the_episode():
    world = RobotMaze(seed=0)
    total, steps, info = drive_along(world, shortest_path(MAZE))
    assert info is not None and info["is_success"]
    assert world.cell() == MAZE.goal and total >= 1.0 - 1e-9
    assert steps < 14 * 6  # 14 cells, about 2-4 control steps each


def test_shaping_adds_gamma_phi_next_minus_phi():
    plain, shaped = RobotMaze(seed=0), RobotMaze(seed=0, shaping=True, gamma=0.9)
    for act in [(0, 1)] * 6:
        phi = shaped.potential()
        _, r0, _, _ = plain.step(act)
        _, r1, _, _ = shaped.step(act)
        assert r1 == pytest.approx(r0 + 0.9 * shaped.potential() - phi)


@pytest.mark.parametrize("kwargs", [dict(p=1.5), dict(p=-0.1), dict(top_speed=0), dict(substeps=0),
                                    dict(action_noise=-1)])
def test_bad_arguments_are_errors(kwargs):
    with pytest.raises(ValueError):
        RobotMaze(**kwargs)
