"""The Dyna loop: learning tests on small fast settings, and the loop's own guarantees."""

import numpy as np
import pytest

from dyna_robot.report.agents import tabular_dyna_q
from dyna_robot.loop_parts import Learner, World, WorldModel
from dyna_robot.dyna import run_dyna
from dyna_robot.report.evaluation import greedy_path_lengths, random_walk_lengths
from dyna_robot.report.policies import EpsilonGreedy
from dyna_robot.report.tabular import ConstantGain
from dyna_robot.worlds import GridWorld

OPTIMUM = 14


def textbook_agent(world, n_lanes, seed, model="table", start="visited_pair"):
    rng = np.random.default_rng(seed)
    model_part, learner = tabular_dyna_q(world, n_lanes, policy=EpsilonGreedy(0.1),
                                         gain=ConstantGain(0.1), gamma=0.95, rng=rng,
                                         model=model, start=start)
    return model_part, learner, rng


def test_dyna_q_n50_finds_a_near_shortest_greedy_path_within_5_trials():
    world = GridWorld()
    n_lanes = 30
    model, learner, rng = textbook_agent(world, n_lanes, seed=0)
    best = np.full(n_lanes, np.inf)
    for _ in range(5):
        run_dyna(world, model, learner, n_trials=1, n_hypothetical=50, rng=rng)
        best = np.minimum(best, greedy_path_lengths(world, learner.greedy_actions()))
    assert np.mean(best <= 1.2 * OPTIMUM) >= 0.9


def test_planning_makes_learning_faster_than_no_planning():
    world = GridWorld()
    runs = 20
    model, learner, rng = textbook_agent(world, 2 * runs, seed=1)
    result = run_dyna(world, model, learner, n_trials=6,
                      n_hypothetical=np.repeat([0, 50], runs), rng=rng)
    no_plan, plan = result.steps_per_trial[:runs], result.steps_per_trial[runs:]
    assert plan[:, 1:].mean() < 0.25 * no_plan[:, 1:].mean()
    assert plan[:, -1].mean() < 2 * OPTIMUM
    # the agent got better: later trials far shorter than the first
    assert plan[:, -1].mean() < 0.1 * plan[:, 0].mean()


def test_first_trial_is_a_random_walk():
    world = GridWorld()
    model, learner, rng = textbook_agent(world, 200, seed=2)
    result = run_dyna(world, model, learner, n_trials=1, n_hypothetical=5, rng=rng)
    walk = random_walk_lengths(world, 4000, np.random.default_rng(3))
    assert result.steps_per_trial[:, 0].mean() == pytest.approx(walk.mean(), rel=0.2)


def test_perfect_model_learns_the_second_trial_better_than_a_learned_table():
    world = GridWorld()
    runs = 20
    table, table_q, rng = textbook_agent(world, runs, seed=4)
    perfect, perfect_q, rng2 = textbook_agent(world, runs, seed=4, model="perfect", start="any_state")
    t = run_dyna(world, table, table_q, n_trials=2, n_hypothetical=50, rng=rng)
    p = run_dyna(world, perfect, perfect_q, n_trials=2, n_hypothetical=50, rng=rng2)
    assert p.steps_per_trial[:, 1].mean() < t.steps_per_trial[:, 1].mean()
    assert p.steps_per_trial[:, 1].mean() < 1.5 * OPTIMUM


@pytest.mark.parametrize("skip", [True, False])
def test_planning_before_any_reward_changes_nothing(skip):
    # 10 real steps cannot reach G (14 away), so no lane ever sees a reward: every
    # hypothetical update is r + gamma * 0 = 0 -- the premise of skip_idle_planning
    world = GridWorld()
    model, learner, rng = textbook_agent(world, 8, seed=5)
    result = run_dyna(world, model, learner, n_trials=3, n_hypothetical=20, rng=rng,
                      max_steps_per_trial=10, skip_idle_planning=skip)
    assert result.truncated.all()
    assert not learner.q.any()
    assert (result.hypothetical_updates == 0) == skip
    assert result.real_updates == 8 * 3 * 10


def test_same_seed_same_numbers_and_another_seed_others():
    world = GridWorld(p=0.8)

    def steps(seed):
        model, learner, rng = textbook_agent(world, 6, seed)
        return run_dyna(world, model, learner, n_trials=4, n_hypothetical=5, rng=rng).steps_per_trial

    np.testing.assert_array_equal(steps(7), steps(7))
    assert not np.array_equal(steps(7), steps(8))


def test_bad_loop_arguments_are_errors():
    world = GridWorld()
    model, learner, rng = textbook_agent(world, 2, seed=0)
    with pytest.raises(ValueError, match="n_trials"):
        run_dyna(world, model, learner, n_trials=0, n_hypothetical=5, rng=rng)
    with pytest.raises(ValueError, match="n_hypothetical"):
        run_dyna(world, model, learner, n_trials=1, n_hypothetical=-1, rng=rng)


class _LineWorld(World):
    """States 0..5 on a line (as 1-vectors), the goal at 5; for the k-step rollouts."""

    def reset(self, lanes):
        return np.zeros((len(lanes), 1))

    def step(self, lanes, x, a, rng):
        x_next = np.minimum(x + 1, 5)
        return x_next, (x_next[:, 0] == 5).astype(float), x_next[:, 0] == 5


class _CountingModel(WorldModel):
    """Starts every branch at 2 (and, for half the branches, answers 'unknown' at x = 3):
    x' = x + 1 (the true dynamics); the goal 5 ends a branch."""

    def __init__(self):
        self.seen = []

    def observe(self, *args):
        pass

    def sample_starts(self, lanes, n, rng):
        return np.full((n, len(lanes), 4, 1), 2.0), None

    def predict(self, lanes, x, a, rng):
        self.seen.append(x[..., 0].copy())
        known = np.ones(x.shape[:-1], bool)
        known[:, 2:] = x[:, 2:, 0] != 3
        return np.zeros(x.shape[:-1]), x + 1, known

    def is_terminal(self, x):
        return x[..., 0] >= 5


class _RecordingLearner(Learner):
    n_lanes = 1

    def __init__(self):
        self.hypothetical = []

    def act(self, lanes, x, hypothetical=False):
        return np.zeros(np.shape(x)[:-1], dtype=int)

    def update(self, lanes, x, a, r, x_next, mask=None, hypothetical=False):
        if hypothetical:
            self.hypothetical.append((x[..., 0].copy(), None if mask is None else mask.copy()))


def test_k_step_rollouts_continue_from_the_prediction_and_stop_at_unknown_or_terminal():
    model, learner = _CountingModel(), _RecordingLearner()
    run_dyna(_LineWorld(), model, learner, n_trials=1, n_hypothetical=1, rng=np.random.default_rng(0),
             skip_idle_planning=False, rollout_length=10)
    # every rollout: starts at 2, continues 3, 4 (x' = 5 is the goal: the branch ends there)
    first = model.seen[:3]
    assert [float(s[0, 0]) for s in first] == [2.0, 3.0, 4.0]
    assert len(model.seen) % 3 == 0  # no rollout goes past the terminal state
    masks = [m for _, m in learner.hypothetical[:3]]
    assert masks[0] is None  # all known at x = 2
    assert masks[1][0].tolist() == [True, True, False, False]  # unknown at x = 3 ...
    assert masks[2][0].tolist() == [True, True, False, False]  # ... and those branches stay ended


def test_rollout_length_one_is_the_reports_single_step():
    model, learner = _CountingModel(), _RecordingLearner()
    run_dyna(_LineWorld(), model, learner, n_trials=1, n_hypothetical=3, rng=np.random.default_rng(0),
             skip_idle_planning=False)
    assert all(float(s[0, 0]) == 2.0 for s in model.seen)
    with pytest.raises(ValueError, match="rollout_length"):
        run_dyna(_LineWorld(), model, learner, n_trials=1, n_hypothetical=1,
                 rng=np.random.default_rng(0), rollout_length=0)


class _SometimesNothingModel(_CountingModel):
    """Has something to imagine only at every third call of ``sample_starts``; None
    ("nothing to imagine") otherwise, as a robot model before its first fit."""

    def __init__(self):
        super().__init__()
        self.asked = 0

    def sample_starts(self, lanes, n, rng):
        self.asked += 1
        return super().sample_starts(lanes, n, rng) if self.asked % 3 == 0 else None


def test_no_starts_mean_no_hypothetical_experience_this_step():
    model, learner = _SometimesNothingModel(), _RecordingLearner()
    result = run_dyna(_LineWorld(), model, learner, n_trials=2, n_hypothetical=1,
                      rng=np.random.default_rng(0), skip_idle_planning=False)
    # 5 real steps a trial, each followed by one planning call: 10 calls, 3 of them with starts
    assert result.real_updates == 10 and model.asked == 10
    assert len(model.seen) == 3 and len(learner.hypothetical) == 3
    assert result.hypothetical_updates == 3  # only what was imagined is counted


def test_a_model_whose_starts_fix_the_action_says_so_and_gets_one_step_experiences():
    world = GridWorld()
    model, learner, rng = textbook_agent(world, 1, seed=0)
    assert model.starts_fix_actions and not _CountingModel().starts_fix_actions
    with pytest.raises(ValueError, match="one-step"):
        run_dyna(world, model, learner, n_trials=1, n_hypothetical=1, rng=rng, rollout_length=2)
