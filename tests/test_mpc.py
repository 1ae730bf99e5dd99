"""Model-predictive control: the optimisers on known objectives, the batched scoring
against a loop over candidates, and a quick run that beats a random policy."""

import numpy as np
import pytest
import torch

from dyna_robot.mpc import MPCConfig, train
from dyna_robot.mpc.run import build
from dyna_robot.robot.driver import STREAMS
from dyna_robot.seeding import spawn_streams
from dyna_robot.mpc.planners import CEM, RandomShooting

torch.set_num_threads(1)
TARGET = torch.tensor([[0.5, -0.3], [0.2, 0.9], [-0.7, 0.0]])  # a known best sequence


def quadratic(actions):
    """Score of a sequence: minus its squared distance to TARGET (best: TARGET itself);
    ``actions``: (lanes, n, horizon, action_dim), every lane the same objective."""
    return -((actions - TARGET) ** 2).sum(dim=(-2, -1))


def per_lane(targets):
    """Lane i's score: minus the squared distance to targets[i]."""
    return lambda actions: -((actions - targets[:, None]) ** 2).sum(dim=(-2, -1))


def test_cem_finds_the_best_sequence_and_its_distribution_narrows():
    cem = CEM(3, 2, candidates=200, iterations=8, generator=torch.Generator().manual_seed(0))
    best = cem.plan(quadratic)[0]
    assert float((best - TARGET).abs().max()) < 0.05
    assert cem.history[-1] < 0.5 * cem.history[0]  # the Gaussian narrowed
    assert all(b <= a + 1e-6 for a, b in zip(cem.history, cem.history[1:]))


def test_cem_warm_start_shifts_the_plan_by_one_step():
    cem = CEM(3, 2, candidates=200, iterations=8, generator=torch.Generator().manual_seed(0))
    plan = cem.plan(quadratic)[0]
    torch.testing.assert_close(cem.mean[0, :2], plan[1:], atol=0.05, rtol=0)
    assert float(cem.mean[0, 2].abs().max()) == 0.0
    cem.reset()
    assert float(cem.mean.abs().max()) == 0.0


def test_random_shooting_gets_close_with_many_candidates_and_cem_beats_it():
    shooting = RandomShooting(3, 2, candidates=2000, generator=torch.Generator().manual_seed(0))
    cem = CEM(3, 2, candidates=400, iterations=5, generator=torch.Generator().manual_seed(0))
    best_random = shooting.plan(quadratic)
    best_cem = cem.plan(quadratic)  # 2000 scores in all, as random shooting
    assert float(quadratic(best_random)) > -1.0
    assert float(quadratic(best_cem)) > float(quadratic(best_random))
    with pytest.raises(ValueError):
        CEM(3, 2, elite_fraction=0.0)


def test_lanes_are_separate_searches_and_one_lane_draws_as_before():
    targets = torch.stack([TARGET, -TARGET, TARGET.flip(0)])
    cem = CEM(3, 2, candidates=200, iterations=8, generator=torch.Generator().manual_seed(0))
    cem.reset(lanes=3)
    best = cem.plan(per_lane(targets))
    assert float((best - targets).abs().max()) < 0.05  # each lane found its own target
    # planning a subset of the lanes moves only theirs
    before = cem.mean.clone()
    cem.plan(per_lane(targets[[2]]), lanes=[2])
    torch.testing.assert_close(cem.mean[:2], before[:2], atol=0, rtol=0)
    assert not torch.equal(cem.mean[2], before[2])
    # one lane: the same generator calls as the search without lanes (draws of (n, k, a))
    g = torch.Generator().manual_seed(3)
    noise = torch.randn((200, 3, 2), generator=g)
    one = CEM(3, 2, candidates=200, iterations=1, generator=torch.Generator().manual_seed(3))
    seen = []
    one.plan(lambda actions: seen.append(actions) or quadratic(actions))
    torch.testing.assert_close(seen[0][0], torch.clamp(0.5 * noise, -1, 1), atol=0, rtol=0)
    shooting = RandomShooting(3, 2, candidates=50, generator=torch.Generator().manual_seed(0))
    shooting.reset(lanes=2)
    assert shooting.plan(per_lane(targets[:2])).shape == (2, 3, 2)


def test_batched_scoring_equals_a_loop_over_candidates():
    config = MPCConfig(model_hidden=16, model_layers=2, ensemble_size=3, n_elites=2, horizon=4,
                       candidates=10, value_bootstrap=True)
    learner = build(config, spawn_streams(0, STREAMS)).learner
    ens = learner.model.ensemble
    # two lanes (two states planned side by side), 7 candidates each
    obs = np.array([[0.1, 0.4, 0.0, 0.0], [0.6, 0.2, 0.1, -0.1]])
    actions = torch.rand(2, 7, 4, 2, generator=torch.Generator().manual_seed(1)) * 2 - 1
    members = torch.tensor([[0, 1, 1, 0, 1, 1, 1], [1, 1, 0, 0, 0, 1, 0]])
    with torch.no_grad():
        batched = learner.predicted_returns(obs, actions, members)
        assert batched.shape == (2, 7)
        for lane, i in ((lane, i) for lane in range(2) for i in range(7)):
            state, total = torch.as_tensor(obs[lane], dtype=torch.float32)[None], 0.0
            member = ens.elite_index[members[lane, i]][None]
            for t in range(4):
                mean, _ = ens(state, actions[lane, i, t][None], member)
                total += config.gamma ** t * float(mean[0, 0, 4])
                state = state + mean[0, :, :4]
            total += config.gamma ** 4 * float(learner.value(state)[0])
            assert float(batched[lane, i]) == pytest.approx(total, rel=1e-5, abs=1e-6)


@pytest.mark.slow  # an MPC run and a random one: 2-4 s
def test_quick_mpc_run_beats_a_random_policy_on_the_corridor(tmp_path):
    settings = dict(maze_map="S...G\n", total_steps=300, init_steps=100,
                    max_episode_steps=40, ensemble_size=3, n_elites=2, model_hidden=32,
                    model_layers=2, model_train_freq=50, model_max_epochs=10, eval_every=100,
                    eval_episodes=2, checkpoint_every=0, horizon=8, candidates=100,
                    cem_iterations=3)
    result = train(MPCConfig(**settings), seed=0, out_dir=tmp_path, progress=False)
    rows = result["rows"]
    assert rows[0]["eval_success"] == 0.0  # before the model: random actions do not get there
    assert rows[-1]["eval_success"] == 1.0 and rows[-1]["eval_steps"] < 20


# -- the grid world's exhaustive search ------------------------------------------------
from dyna_robot.report.agents import tabular_dyna_q  # noqa: E402
from dyna_robot.mpc.table_mpc import TableMPC  # noqa: E402
from dyna_robot.report.policies import EpsilonGreedy  # noqa: E402
from dyna_robot.report.tabular import ConstantGain  # noqa: E402
from dyna_robot.worlds import GridWorld  # noqa: E402
from dyna_robot.worlds.grid import UP  # noqa: E402


def _grid_mpc(horizon, n_lanes=1):
    world = GridWorld()
    rng = np.random.default_rng(0)
    model, q = tabular_dyna_q(world, n_lanes, policy=EpsilonGreedy(0.0), gain=ConstantGain(0.5),
                              gamma=0.9, rng=rng, model="perfect")
    return world, model, q, TableMPC(q, model, world, horizon)


def test_grid_search_finds_the_goal_within_its_horizon():
    world, model, q, mpc = _grid_mpc(horizon=2)
    below_goal = world.maze.state(2, 8)  # two steps below G (0, 8)
    scores = mpc.first_action_scores(np.array([0]), np.array([below_goal]))[0]
    assert scores[UP] == pytest.approx(0.9)  # r = 1 at the second step, discounted once
    assert np.argmax(scores) == UP and mpc.act(np.array([0]), np.array([below_goal]))[0] == UP
    # one step short of seeing it: every first action scores 0 (nothing known beyond)
    short = TableMPC(q, model, world, 1).first_action_scores(np.array([0]), np.array([below_goal]))
    assert np.allclose(short, 0.0)


def test_grid_search_scores_equal_a_loop_over_sequences():
    world, model, q, mpc = _grid_mpc(horizon=3, n_lanes=2)
    q.q[:] = np.random.default_rng(1).random(q.q.shape)  # some bootstrap values
    lanes, states = np.array([0, 1]), np.array([world.maze.start_state, world.maze.state(4, 4)])
    batched = mpc.first_action_scores(lanes, states)
    for i, (lane, x0) in enumerate(zip(lanes, states)):
        best = np.full(4, -np.inf)
        for seq in mpc.sequences:
            x, total, discount = x0, 0.0, 1.0
            for a in seq:
                r, x2, _ = model.predict(np.array([lane]), np.array([x]), np.array([a]), None)
                total += discount * r[0]
                discount *= q.gamma
                x = x2[0]
                if x == world.goal_state:
                    break
            else:
                total += discount * q.q[lane, x].max()
            best[seq[0]] = max(best[seq[0]], total)
        np.testing.assert_allclose(batched[i], best)
