"""How robot runs start and are scored (the robot evaluation protocol): random and given
start cells in the robot maze, the fixed spread evaluation set, the driver's evaluation
from it, and the measures over seeds (sustained success, area under the curve, IQM, bootstrap intervals)."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from dyna_robot.stats.paired import bootstrap_generator
from dyna_robot.robot.config import RobotRunConfig
from dyna_robot.robot.driver import evaluate
from dyna_robot.robot.parts import EvaluatedPolicy
from dyna_robot.analysis.over_seeds import (bootstrap_interval, final_success, iqm, ratio_interval,
                                            ratio_of_medians, reach, steps_or_budget, success_auc,
                                            summary, sustained_step)
from dyna_robot.robot.evaluation_protocol import ROBOT_PROTOCOL, protocol_settings
from dyna_robot.robot.world import RobotWorld
from dyna_robot.worlds.maze import dyna_maze, parse_maze, spread_cells, start_cells
from dyna_robot.worlds.robot_env import RobotMazeEnv

MAZE = dyna_maze()
N_CELLS = 46  # 54 cells of Fig. 2, less 7 obstacles and G


def cell_of(env):
    """The robot's cell, checking that it stands still at the cell's centre."""
    x, y, vx, vy = env.world.state()
    row, col = int(y), int(x)
    assert (x, y, vx, vy) == pytest.approx((col + 0.5, row + 0.5, 0.0, 0.0))
    return row, col


# -- 1. where a trial starts ----------------------------------------------------------------------

def test_the_start_cells_are_every_free_cell_but_g():
    cells = start_cells(MAZE)
    assert len(cells) == N_CELLS == len(set(cells))
    assert MAZE.start in cells and MAZE.goal not in cells
    assert not any(MAZE.obstacles[c] for c in cells)


def test_random_starts_cover_many_free_cells_repeatably_and_never_obstacles_or_g():
    env = RobotMazeEnv(start="random")
    starts = []
    for seed in range(40):
        env.reset(seed=seed)
        starts.append(cell_of(env))
    assert len(set(starts)) >= 15  # 40 uniform draws from 46 cells: about 27 distinct
    assert all(not MAZE.obstacles[c] and c != MAZE.goal for c in starts)
    again = RobotMazeEnv(start="random")
    for seed, cell in zip(range(40), starts):
        again.reset(seed=seed)
        assert cell_of(again) == cell  # the same seed, the same start
    unseeded = set()
    for _ in range(10):  # without a seed the draws go on from the env's generator
        env.reset()
        unseeded.add(cell_of(env))
    assert len(unseeded) > 1


def test_a_fixed_start_is_s_and_draws_nothing_from_the_generator():
    """start="fixed" is the old world: S, and the trial's noise is the seed's first draws."""
    env = RobotMazeEnv()
    for seed in (0, 3):
        env.reset(seed=seed)
        assert cell_of(env) == MAZE.start
        assert env.np_random.bit_generator.state == np.random.default_rng(seed).bit_generator.state


def test_a_cell_option_starts_there_whatever_start_says_and_draws_nothing():
    trajectories = []
    for start in ("fixed", "random"):
        env = RobotMazeEnv(start=start, action_noise=0.2)
        obs, _ = env.reset(seed=5, options={"cell": (4, 7)})
        assert cell_of(env) == (4, 7)
        np.testing.assert_allclose(obs, [7.5 / 9, 4.5 / 6, 0, 0], rtol=1e-6)
        trajectories.append([env.step(np.array([0.3, -0.6]))[0] for _ in range(20)])
    np.testing.assert_array_equal(trajectories[0], trajectories[1])  # the same noise too


@pytest.mark.parametrize("cell, words", [
    ((1, 2), "obstacle"), ((0, 8), "goal G"), ((6, 0), "outside"), ((0, -1), "outside"),
    ((1,), "(row, col)"), ("a", "(row, col)"), ((1.0, 2), "row"),
])
def test_a_cell_option_that_is_no_start_is_refused_saying_why(cell, words):
    env = RobotMazeEnv()
    with pytest.raises(ValueError, match=words.replace("(", r"\(").replace(")", r"\)")):
        env.reset(seed=0, options={"cell": cell})


def test_unknown_reset_options_and_start_values_are_refused():
    with pytest.raises(ValueError, match="cel"):
        RobotMazeEnv().reset(seed=0, options={"cel": (0, 0)})
    with pytest.raises(ValueError, match="start"):
        RobotMazeEnv(start="anywhere")
    RobotMazeEnv().reset(seed=0, options={})  # empty options: the default start


def test_the_random_start_environment_passes_gymnasiums_checker():
    check_env(RobotMazeEnv(start="random", action_noise=0.1), skip_render_check=True)


def test_a_random_start_run_trains_from_many_cells():
    """The training world (``RobotWorld``) starts each trial where the config says."""
    world = RobotWorld(RobotRunConfig(start="random"), np.random.SeedSequence(0))
    starts = set()
    for _ in range(15):
        world.reset([0])
        starts.add(cell_of(world.env))
    assert len(starts) >= 5
    fixed = RobotWorld(RobotRunConfig(), np.random.SeedSequence(0))
    for _ in range(3):
        fixed.reset([0])
        assert cell_of(fixed.env) == MAZE.start


# -- 2. the spread evaluation set -----------------------------------------------------------------

def test_spread_cells_are_distinct_start_cells_the_same_every_time():
    for n in (1, 10, 20, N_CELLS):
        cells = spread_cells(MAZE, n)
        assert len(cells) == n == len(set(cells))
        assert set(cells) <= set(start_cells(MAZE))
        assert cells == spread_cells(dyna_maze(), n)  # deterministic, no draw
    assert spread_cells(MAZE, N_CELLS) == start_cells(MAZE)
    assert {r for r, _ in spread_cells(MAZE, 10)} == set(range(6))  # every row of the maze
    # the centred systematic sample: of a corridor's 5 start cells, the 2nd and the 4th
    assert spread_cells(parse_maze("S....G\n"), 2) == [(0, 1), (0, 3)]
    with pytest.raises(ValueError, match="only 46 cells"):
        spread_cells(MAZE, N_CELLS + 1)
    with pytest.raises(ValueError, match=">= 1"):
        spread_cells(MAZE, 0)


class StandStill(EvaluatedPolicy):
    """An evaluation policy that never moves, recording where each trial starts."""

    def __init__(self):
        self.starts, self._first = [], False

    def new_trial(self):
        self._first = True

    def mean_action(self, obs):
        if self._first:  # the first observation of a trial: where the reset put the robot
            self.starts.append(obs[0].copy())
            self._first = False
        return np.zeros((len(obs), 2))


def started_cells(policy):
    return [(int(o[1] * 6), int(o[0] * 9)) for o in policy.starts]


def test_a_spread_evaluation_starts_each_trial_at_its_cell():
    config = RobotRunConfig(eval_starts="spread", eval_episodes=8, max_episode_steps=3)
    policy = StandStill()
    seeds = list(range(100, 108))
    evaluate(policy, config, seeds)
    assert started_cells(policy) == spread_cells(MAZE, 8)
    for obs, (row, col) in zip(policy.starts, spread_cells(MAZE, 8)):
        np.testing.assert_allclose(obs, [(col + 0.5) / 9, (row + 0.5) / 6, 0, 0], rtol=1e-6)
    # the same set whatever the training starts are, and repeatable
    again = StandStill()
    evaluate(again, RobotRunConfig(eval_starts="spread", eval_episodes=8, max_episode_steps=3,
                                   start="random"), seeds)
    assert started_cells(again) == spread_cells(MAZE, 8)


class Drive(EvaluatedPolicy):
    """A policy that moves: right and down, so walls, noise and shaping all count."""

    def new_trial(self):
        pass

    def mean_action(self, obs):
        return np.tile([0.8, 0.5], (len(obs), 1))


def old_evaluate(seeds, max_steps):
    """The evaluation before the protocol, written out: the default world, reset by seed alone."""
    env = RobotMazeEnv(observation="state", maze_map=None, shaping="smooth", gamma=1.0,
                       action_noise=0.1, p=1.0)
    returns, steps = [], []
    for seed in seeds:
        env.reset(seed=seed)
        total, t, ended = 0.0, 0, False
        while not ended and t < max_steps:
            _, r, terminated, truncated, _ = env.step(np.array([0.8, 0.5]))
            total, t, ended = total + r, t + 1, terminated or truncated
        returns.append(total)
        steps.append(t)
    return np.mean(returns), np.mean(steps)


def test_the_default_evaluation_is_the_old_one_from_s():
    seeds = [11, 12, 13]
    default = evaluate(Drive(), RobotRunConfig(max_episode_steps=40), seeds)
    explicit = evaluate(Drive(), RobotRunConfig(max_episode_steps=40, start="fixed",
                                                eval_starts="train"), seeds)
    assert default == explicit
    assert (default["eval_return"], default["eval_steps"]) == old_evaluate(seeds, 40)
    policy = StandStill()
    evaluate(policy, RobotRunConfig(max_episode_steps=2), seeds)
    assert started_cells(policy) == [MAZE.start] * 3


def test_a_random_start_evaluation_is_seeded_and_starts_in_several_cells():
    config = RobotRunConfig(start="random", max_episode_steps=30)
    seeds = list(range(10))
    first, second = StandStill(), StandStill()
    evaluate(first, config, seeds)
    evaluate(second, config, seeds)
    assert started_cells(first) == started_cells(second) and len(set(started_cells(first))) >= 4
    assert evaluate(Drive(), config, seeds) == evaluate(Drive(), config, seeds)


# -- 3. the settings -------------------------------------------------------------------------------

PENDULUM = dict(env_id="Pendulum-v1", termination="none")


@pytest.mark.parametrize("kwargs, words", [
    (dict(start="middle"), ("start", "'middle'", "'fixed'", "'random'")),
    (dict(eval_starts="all"), ("eval_starts", "'all'", "'train'", "'spread'")),
    (dict(**PENDULUM, start="random"), ("start='random'", "Pendulum-v1")),
    (dict(**PENDULUM, eval_starts="spread"), ("eval_starts='spread'", "Pendulum-v1")),
    (dict(eval_starts="spread", eval_episodes=N_CELLS + 1), ("eval_episodes", "47", "46 cells")),
    (dict(eval_starts="spread", eval_episodes=3, maze_map="S.G\n"), ("eval_episodes", "only 2")),
])
def test_start_settings_that_cannot_work_are_refused_naming_the_setting(kwargs, words):
    with pytest.raises(ValueError) as caught:
        RobotRunConfig(**kwargs)
    for word in words:
        assert word in str(caught.value), (word, str(caught.value))


def test_start_settings_reach_the_world_and_default_to_the_old_behaviour():
    assert RobotRunConfig().env_settings()["start"] == "fixed"
    assert RobotRunConfig(start="random").make_env().start == "random"
    RobotRunConfig(eval_starts="spread", eval_episodes=N_CELLS)  # every cell: allowed
    RobotRunConfig(**PENDULUM)  # a Gymnasium task keeps the defaults
    saved = {k: v for k, v in RobotRunConfig(total_steps=7).to_dict().items()
             if k not in ("start", "eval_starts")}  # a run saved before the settings existed
    assert RobotRunConfig.from_dict(saved) == RobotRunConfig(total_steps=7, start="fixed",
                                                             eval_starts="train")


# -- 4. the measures -------------------------------------------------------------------------------

def rows(successes, every=500):
    return [{"step": every * i, "eval_success": s} for i, s in enumerate(successes)]


def test_sustained_success_waits_out_a_dip_and_needs_the_evaluations_to_exist():
    dip = rows([0.0, 0.9, 0.5, 0.9, 1.0, 0.95])
    assert sustained_step(dip) == 1500  # 0.9 at 500, then the dip: not sustained there
    assert sustained_step(dip, hold=0) == 500
    assert sustained_step(dip, hold=1) == 1500
    assert sustained_step(dip, threshold=0.96, hold=0) == 2000
    too_early = rows([0.0, 0.9, 0.95])  # at the threshold from 500, but only one more evaluation
    assert sustained_step(too_early) is None and sustained_step(too_early, hold=1) == 500
    assert sustained_step(rows([0.2, float("nan"), 1.0, 1.0])) is None  # NaN is not a success
    assert steps_or_budget(dip, total_steps=6000) == (1500.0, True)
    assert steps_or_budget(too_early, total_steps=6000) == (6000.0, False)


def test_the_area_under_a_step_curve_and_the_final_success():
    curve = [{"step": 0, "eval_success": 0.0}, {"step": 1000, "eval_success": 0.5},
             {"step": 3000, "eval_success": 1.0}]
    # 0 over [0, 1000), 0.5 over [1000, 3000), 1 over [3000, 4000): (0 + 1000 + 1000) / 4000
    assert success_auc(curve, total_steps=4000) == pytest.approx(0.5)
    assert success_auc(curve + [{"step": 4000, "eval_success": 0.0}], 4000) == pytest.approx(0.5)
    stopped = [{"step": 0, "eval_success": 0.0}, {"step": 1000, "eval_success": 1.0}]
    assert success_auc(stopped, total_steps=4000) == pytest.approx(0.75)  # the last value holds
    assert success_auc(rows([1.0] * 5), total_steps=2000) == pytest.approx(1.0)
    assert final_success(curve) == 1.0
    assert np.isnan(success_auc([{"step": 0, "eval_success": float("nan")}], 100))
    with pytest.raises(ValueError, match="total_steps"):
        success_auc(curve, total_steps=0)


def test_the_interquartile_mean():
    assert iqm([1, 2, 3, 4, 5, 6, 7, 100]) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert iqm([10, 1, 2, 3, 4]) == pytest.approx(3.0)  # int(5 / 4) = 1 cut each end: 2, 3, 4
    assert iqm([2.0, 4.0]) == pytest.approx(3.0)  # fewer than 4 values: none cut
    stats = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(0)
    for n in range(1, 14):
        x = rng.exponential(size=n)
        assert iqm(x) == pytest.approx(stats.trim_mean(x, 0.25))
    with pytest.raises(ValueError):
        iqm([1.0, float("nan")])


def test_a_bootstrap_interval_holds_its_value_and_repeats_with_its_seed():
    steps = [1000.0, 1500.0, 2000.0, 2500.0, 6000.0, 1800.0, 2200.0]
    median = bootstrap_interval(steps, "median", seed=3, n_bootstrap=2000)
    assert median["value"] == 2000.0 and median["n"] == 7 and median["level"] == 0.95
    low, high = median["ci"]
    assert low <= 2000.0 <= high and low < high
    assert bootstrap_interval(steps, "median", seed=3, n_bootstrap=2000) == median
    # (a median's bounds are data values, so another seed's are often the same; an IQM's are not)
    assert (bootstrap_interval(steps, "iqm", seed=4, n_bootstrap=2000)["ci"]
            != bootstrap_interval(steps, "iqm", seed=3, n_bootstrap=2000)["ci"])
    # resampled from the analysis stream of the seed, runs drawn with replacement
    x = np.array(steps)
    by_hand = np.median(x[bootstrap_generator(3).integers(0, 7, size=(2000, 7))], axis=1)
    assert median["ci"] == pytest.approx(np.quantile(by_hand, [0.025, 0.975]).tolist())
    mid = bootstrap_interval(steps, "iqm", seed=3)
    assert mid["value"] == pytest.approx(iqm(steps)) and mid["ci"][0] <= mid["value"] <= mid["ci"][1]
    assert bootstrap_interval(steps, np.mean, seed=3)["value"] == pytest.approx(np.mean(steps))
    narrow = bootstrap_interval(steps, "median", seed=3, level=0.5)
    assert low <= narrow["ci"][0] <= narrow["ci"][1] <= high
    with pytest.raises(ValueError, match="statistic"):
        bootstrap_interval(steps, "mean", seed=3)
    with pytest.raises(ValueError, match="at least 2"):
        bootstrap_interval([1000.0], "median", seed=3)
    with pytest.raises(ValueError, match="steps_or_budget"):
        bootstrap_interval([1000.0, float("nan")], "median", seed=3)


def test_a_ratio_of_identical_samples_is_one():
    steps = [1200.0, 3000.0, 1800.0, 2500.0, 4000.0]
    same = ratio_interval(steps, steps, seed=0)
    assert same["ratio"] == 1.0 and same["ci"][0] <= 1.0 <= same["ci"][1]
    assert same["n_a"] == same["n_b"] == 5 and same["level"] == 0.95
    assert ratio_interval(steps, steps, seed=0) == same
    half = ratio_interval(np.array(steps) / 2, steps, seed=0, statistic="iqm")
    assert half["ratio"] == pytest.approx(0.5) and half["ci"][0] <= 0.5 <= half["ci"][1]
    assert ratio_interval(steps, steps[:3], seed=0)["n_b"] == 3
    with pytest.raises(ValueError, match="> 0"):
        ratio_interval(steps, [0.0, 0.0, 100.0], seed=0)
    with pytest.raises(ValueError, match=">= 0"):
        ratio_interval(steps, [-1.0, 2.0], seed=0)


# -- 5. the experiments' scoring -----------------------------------------------------------------

def test_the_protocol_settings_make_a_valid_config_at_full_scale_and_quick():
    for quick in (False, True):
        config = RobotRunConfig(**protocol_settings(quick))
        assert (config.start, config.eval_starts) == ("random", "spread")
    assert ROBOT_PROTOCOL["eval_episodes"] >= 20  # ">= 20 start positions"
    assert protocol_settings(False) is not ROBOT_PROTOCOL  # a copy: no run changes the protocol


def test_reach_scores_each_seed_by_its_sustained_step_or_its_budget():
    late = [dict(r, updates=10 * r["step"]) for r in rows([0.0, 0.9, 0.5, 0.9, 1.0, 0.95])]
    never = [dict(r, updates=10 * r["step"]) for r in rows([0.0, 0.9, 0.95])]
    steps, reached = reach([late, never], total_steps=6000)
    assert steps.tolist() == [1500.0, 6000.0] and reached.tolist() == [True, False]
    updates, _ = reach([late, never], total_steps=6000, x="updates")
    assert updates.tolist() == [15000.0, 10000.0]  # at the sustained row; else the last row's


def test_the_summary_holds_each_measure_with_intervals_and_one_run_has_none():
    runs = [rows([0.0, 0.9, 1.0, 1.0]), rows([0.0, 0.0, 0.0, 0.5]), rows([0.0, 1.0, 1.0, 1.0])]
    out = summary(runs, total_steps=2000, seed=0)
    assert out["reached"] == [True, False, True]
    assert out["steps_to_sustained"]["runs"] == [500.0, 2000.0, 500.0]
    assert out["steps_to_sustained"]["median"]["value"] == 500.0
    assert out["success_auc"]["runs"] == pytest.approx([0.725, 0.125, 0.75])
    assert out["final_success"]["iqm"]["value"] == pytest.approx(2.5 / 3)
    low, high = out["success_auc"]["iqm"]["ci"]
    assert low <= out["success_auc"]["iqm"]["value"] <= high
    one = summary(runs[:1], total_steps=2000, seed=0)
    assert one["steps_to_sustained"]["median"] == {"value": 500.0, "ci": None, "level": 0.95, "n": 1}
    assert ratio_of_medians([500.0], [1000.0, 3000.0], seed=0)["ci"] is None
    assert ratio_of_medians([500.0, 700.0], [1000.0, 3000.0], seed=0) == ratio_interval(
        [500.0, 700.0], [1000.0, 3000.0], seed=0)


class Steer(EvaluatedPolicy):
    """A deterministic policy of the observation: straight at G, damped, blind to walls,
    so some trials reach G early and the others run to the limit."""

    def new_trial(self):
        pass

    def mean_action(self, obs):
        obs = np.asarray(obs)
        goal = np.array([17 / 18, 1 / 12])  # the centre of G's cell (0, 8), as (x, y)
        return np.clip(4 * (goal - obs[:, :2]) - 0.5 * obs[:, 2:], -1, 1)


class SteerSideBySide(Steer):
    """The same policy, asking to play the trials side by side (as MPC does)."""

    side_by_side = True

    def __init__(self):
        self.batches = []

    def new_trials(self, n):
        self.n = n

    def mean_action(self, obs, trials=None):
        assert trials is not None and len(trials) == len(obs) and max(trials) < self.n
        self.batches.append(len(obs))
        return super().mean_action(obs)


def test_side_by_side_evaluation_plays_the_same_trials_as_one_by_one():
    config = RobotRunConfig(eval_starts="spread", eval_episodes=12, max_episode_steps=60, start="random")
    seeds = list(range(200, 212))
    side = SteerSideBySide()
    result = evaluate(side, config, seeds)
    assert result == evaluate(Steer(), config, seeds)
    assert 0 < result["eval_success"] < 1 and result["eval_steps"] < 60  # trials of unequal length
    assert side.batches[0] == 12 and len(side.batches) == 60  # one call per step, not per trial
    assert sorted(side.batches, reverse=True) == side.batches and side.batches[-1] < 12  # ended ones drop out
