"""The continuous robot world: walls hold, runs repeat, rewards."""

import numpy as np
import pytest

from dyna_robot.worlds import dyna_maze, shortest_path
from dyna_robot.worlds.maze import continuous_distances, parse_maze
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


def test_continuous_distances_fall_one_per_cell_along_a_corridor():
    maze = parse_maze("S...G\n")
    fine = continuous_distances(maze, maze.goal, resolution=8)
    assert (fine[:, 32:] == 0).all()  # the goal cell
    at_centres = fine[4, [3, 11, 19, 27]]  # points just left of each cell centre
    np.testing.assert_allclose(np.diff(at_centres), -1.0, atol=1e-9)
    blocked = continuous_distances(MAZE, MAZE.goal)
    assert np.isinf(blocked[8 * 1 + 3, 8 * 2 + 3])  # inside the obstacle at (1, 2)
    assert np.isfinite(blocked[np.repeat(np.repeat(~MAZE.obstacles, 8, 0), 8, 1)]).all()


def test_smooth_shaping_pays_in_proportion_to_progress():
    world = RobotMaze(seed=0, shaping="smooth", gamma=1.0, maze=parse_maze("S...G\n"))
    rewards = []
    for _ in range(4):
        phi = world.potential()
        _, r, _, _ = world.step((1, 0))  # to the right, towards G
        assert r == pytest.approx(world.potential() - phi)
        rewards.append(r)
    assert rewards[0] > 0 and rewards[-1] == pytest.approx(0.5, abs=0.02)  # 0.5 cells per step
    _, r_back, _, _ = world.step((-1, 0))
    assert r_back < 0
    with pytest.raises(ValueError, match="shaping"):
        RobotMaze(shaping="steep")


@pytest.mark.parametrize("kwargs", [dict(p=1.5), dict(p=-0.1), dict(top_speed=0), dict(substeps=0),
                                    dict(action_noise=-1)])
def test_bad_arguments_are_errors(kwargs):
    with pytest.raises(ValueError):
        RobotMaze(**kwargs)


# -- the Gymnasium environments ------------------------------------------------------
import gymnasium as gym  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

import dyna_robot  # noqa: E402,F401  (importing the package registers the ids)
from dyna_robot.worlds.robot_env import RobotMazeEnv  # noqa: E402


@pytest.mark.parametrize("observation", ["state", "pixels"])
def test_the_environments_pass_gymnasiums_checker(observation):
    check_env(RobotMazeEnv(observation=observation, p=0.8, action_noise=0.1), skip_render_check=True)


@pytest.mark.parametrize("env_id", ["DynaRobot/RobotRandom-v0", "DynaRobot/RobotPixelsRandom-v0"])
def test_reset_with_a_seed_repeats_the_episode_after_random_prior_steps(env_id):
    actions = np.random.default_rng(2).uniform(-1, 1, (80, 2)).astype(np.float32)
    a, b = gym.make(env_id), gym.make(env_id)
    a.reset(seed=1)
    for act in actions[:30]:
        a.step(act)
    runs = []
    for env in (a, b):
        obs, _ = env.reset(seed=7)
        trace = [obs]
        for act in actions:
            trace.append(env.step(act)[0])
        runs.append(np.array(trace))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_the_step_limit_truncates_and_info_counts_bumps():
    env = gym.make("DynaRobot/Robot-v0")
    env.reset(seed=0)
    for t in range(200):
        _, _, terminated, truncated, info = env.step(np.array([-1.0, 0.0], dtype=np.float32))
        assert not terminated
    assert truncated and info["bumps"] >= 190 and info["is_success"] is False


def test_the_robot_moves_in_the_pixel_observation():
    env = gym.make("DynaRobot/RobotPixels-v0")
    first, _ = env.reset(seed=0)
    assert first.shape == (64, 64, 3) and first.dtype == np.uint8
    small, *_ = env.step(np.array([0.0, 0.05], dtype=np.float32))  # a sub-pixel move shows
    assert not np.array_equal(first, small)
    for _ in range(4):
        moved, *_ = env.step(np.array([0.0, 1.0], dtype=np.float32))
    changed = np.abs(moved.astype(int) - first.astype(int)).sum(axis=2) > 0
    rows = np.nonzero(changed.any(axis=1))[0]
    assert rows.max() > 30  # the robot went down the image (S is on row 2 of 6)


def test_render_gives_a_larger_picture():
    env = RobotMazeEnv(render_mode="rgb_array", render_size=128)
    env.reset(seed=0)
    assert env.render().shape == (128, 128, 3)


@pytest.mark.parametrize("kwargs", [dict(observation="lidar"), dict(size=0), dict(p=2.0),
                                    dict(render_mode="human"), dict(maze_map="S..\n...\n")])
def test_bad_environment_arguments_are_errors(kwargs):
    with pytest.raises(ValueError):
        RobotMazeEnv(**kwargs)


# -- the discretizing wrapper ---------------------------------------------------------
from dyna_robot.report.agents import tabular_dyna_q  # noqa: E402
from dyna_robot.report.policies import Boltzmann  # noqa: E402
from dyna_robot.report.tabular import ConstantGain  # noqa: E402
from dyna_robot.report.run_by_trial import run_trials  # noqa: E402
from dyna_robot.worlds import GridWorld  # noqa: E402
from dyna_robot.worlds.robot_grid import RobotGridWorld  # noqa: E402


def test_the_wrapper_moves_like_the_grid_world():
    robot, grid = RobotGridWorld(2, seed=1, bump_reward=-1.0), GridWorld(bump_reward=-1.0)
    rng = np.random.default_rng(3)
    states = robot.reset(np.arange(2))
    for _ in range(300):
        actions = rng.integers(0, 4, 2)
        nxt, r, done = robot.step(np.arange(2), states, actions)
        np.testing.assert_array_equal(nxt, grid.next_state[states, actions])
        np.testing.assert_array_equal(r, grid.reward[states, actions])
        states = nxt.copy()
        if done.any():  # a lane that reached G starts again at S
            states[done] = robot.reset(np.flatnonzero(done))


def test_lookup_table_dyna_q_learns_the_robot_through_the_wrapper():
    world = RobotGridWorld(4, seed=0)
    rng = np.random.default_rng(0)
    model, learner = tabular_dyna_q(world, 4, policy=Boltzmann(0.05), gain=ConstantGain(0.5),
                                    gamma=0.9, rng=rng, start="visited_state")
    steps = run_trials(world, model, learner, n_trials=6, n_hypothetical=50, rng=rng)["steps"]
    assert np.median(steps[:, -1]) <= 20 < np.median(steps[:, 0])
    assert (world.control_steps > steps.sum(axis=1)).all()  # each move takes robot steps


def test_an_episode_is_written_as_an_animated_gif(tmp_path):
    from PIL import Image

    from dyna_robot.infra.animation import record_episode, write_gif
    env = RobotMazeEnv(render_mode="rgb_array", render_size=64)
    out = record_episode(env, lambda obs: np.array([0.0, 1.0], dtype=np.float32),
                         tmp_path / "episode.gif", max_steps=12)
    assert out["steps"] == 12 and not out["is_success"]
    with Image.open(tmp_path / "episode.gif") as gif:  # Pillow merges identical frames
        assert 5 <= gif.n_frames <= 13 and gif.size == (64, 64)
    with pytest.raises(ValueError):
        write_gif([], tmp_path / "empty.gif")


def test_a_small_image_draws_the_robot_at_least_min_robot_pixels_wide():
    """At 32 x 32 the robot's true disc is about 2 px across; min_robot_pixels=3 widens the drawing only."""
    def robot_pixels(env):
        frame, _ = env.reset(seed=0)
        return int((np.abs(frame.astype(int) - env.background_image().astype(int)).max(-1) > 10).sum())

    true_size = RobotMazeEnv(observation="pixels", size=32)
    widened = RobotMazeEnv(observation="pixels", size=32, min_robot_pixels=3.0)
    assert robot_pixels(widened) > robot_pixels(true_size) >= 1
    assert robot_pixels(widened) >= 7  # a 3 px disc covers at least about 7 pixels
    assert np.array_equal(true_size.world.state(), widened.world.state())  # physics untouched
    with pytest.raises(ValueError):
        RobotMazeEnv(observation="state").background_image()


def test_a_frame_of_the_mazes_aspect_has_no_border_bands():
    """48 x 32 for the 6 x 9 maze: the maze fills the frame (scale 32/6 both ways, no
    offset); the frame's edge pixels are wall-dark only where an obstacle touches the
    edge, while the square frame's top and bottom rows are all wall (the bands)."""
    from dyna_robot.worlds.robot_env import FREE, GOAL, OBSTACLE, Rasterizer
    fit = Rasterizer(MAZE, 32, width=48)
    assert fit.background.shape == (32, 48, 3) and fit.draw(4.5, 3.5).shape == (32, 48, 3)
    assert fit.scale == pytest.approx(32 / 6) and fit.offset == (0.0, 0.0)
    n_rows, n_cols = MAZE.shape
    edges = [(0, j) for j in range(48)] + [(31, j) for j in range(48)] + \
            [(i, 0) for i in range(32)] + [(i, 47) for i in range(32)]
    for i, j in edges:
        row, col = int((i + 0.5) / fit.scale), int((j + 0.5) / fit.scale)
        pixel = fit.background[i, j]
        if MAZE.obstacles[row, col]:
            assert pixel[0] < (FREE[0] + OBSTACLE[0]) / 2, (i, j)  # mostly wall
        else:  # free or goal, whatever wall the neighbouring cell blends in
            assert pixel[1] > (FREE[1] + OBSTACLE[1]) / 2, (i, j)
    assert np.allclose(fit.background[0, 0], FREE) and np.allclose(fit.background[0, 47], GOAL)
    assert not MAZE.obstacles[:, 0].any() and np.allclose(fit.background[:, 0], FREE)
    square = Rasterizer(MAZE, 32)
    assert np.allclose(square.background[[0, 31]], OBSTACLE)  # 5.3 px bands above and below


def test_a_large_red_robot_is_drawn_at_its_position_in_the_fitted_frame():
    """min_robot_pixels=6 in red at cell (3, 4) of the 48 x 32 frame: a disc of radius 3 px
    centred at pixel (24, 18.7), between pi 2.5^2 and pi 3.5^2 pixels changed, its core
    exactly (230, 20, 20); the physics does not change."""
    from dyna_robot.worlds.robot_env import ROBOT_COLOURS
    env = RobotMazeEnv(observation="pixels", size=32, width=48, min_robot_pixels=6.0,
                       robot_colour="red")
    true_size = RobotMazeEnv(observation="pixels", size=32, width=48)
    frame, _ = env.reset(seed=0, options={"cell": (3, 4)})
    small, _ = true_size.reset(seed=0, options={"cell": (3, 4)})
    assert frame.shape == env.observation_space.shape == (32, 48, 3)
    changed = np.abs(frame.astype(int) - env.background_image().astype(int)).max(-1) > 10
    assert np.pi * 2.5 ** 2 <= changed.sum() <= np.pi * 3.5 ** 2
    rows, cols = np.nonzero(changed)
    assert rows.mean() == pytest.approx(3.5 * 32 / 6, abs=0.5)
    assert cols.mean() == pytest.approx(4.5 * 32 / 6, abs=0.5)
    red = (frame == np.array(ROBOT_COLOURS["red"])).all(-1)
    assert red.sum() >= 15 and not (small == np.array(ROBOT_COLOURS["red"])).all(-1).any()
    small_changed = np.abs(small.astype(int) - true_size.background_image().astype(int)).max(-1) > 10
    assert small_changed.sum() < changed.sum() / 2  # the true 3.2 px disc
    assert np.array_equal(env.world.state(), true_size.world.state())  # physics untouched
    with pytest.raises(ValueError):
        RobotMazeEnv(observation="pixels", robot_colour="green")
    with pytest.raises(ValueError):
        RobotMazeEnv(observation="pixels", width=4)
