"""The neural Q-hat of report §5, and the compositions of model and Q-hat."""

import numpy as np
import pytest

from dyna_robot.dyna import run_dyna
from dyna_robot.infra import cli
from dyna_robot.report.agents import dyna_agent, table_model_neural_q
from dyna_robot.report.mlp import BackpropNetwork
from dyna_robot.report.neural_q import NeuralQ
from dyna_robot.report.policies import Boltzmann
from dyna_robot.report.tabular import ConstantGain, TabularQ
from dyna_robot.report.run_by_trial import run_trials
from dyna_robot.worlds import UP, GridWorld

WORLD = GridWorld()
POLICY = Boltzmann(0.05)


def test_an_update_is_one_backprop_step_towards_r_plus_gamma_max_q():
    q = NeuralQ(WORLD, 2, np.random.default_rng(0), policy=POLICY)
    twin = BackpropNetwork(9, (10,), 1, 2, np.random.default_rng(1), eta=0.05, momentum=0.5,
                           linear_outputs=True)
    for a, b in zip(q.net.weights + q.net.biases, twin.weights + twin.biases):
        b[...] = a
    s, a, s2 = np.array([10, 20]), np.array([2, 1]), np.array([11, 29])
    r = np.array([0.0, 1.0])
    for _ in range(2):  # the second step also checks the momentum
        target = r + 0.9 * q.values([0, 1], s2).max(axis=1)
        twin.train_pattern(q._codes[s, a], target[:, None])
        q.update(np.array([0, 1]), s, a, r, s2)
        for a_, b_ in zip(q.net.weights + q.net.biases, twin.weights + twin.biases):
            np.testing.assert_allclose(a_, b_, atol=1e-12)


def test_the_goal_is_terminal_and_the_reward_pulls_q_up():
    q = NeuralQ(WORLD, 1, np.random.default_rng(2), policy=POLICY)
    below_goal = WORLD.goal_state + 9
    before = q.values([0], [below_goal])[0, UP]
    for _ in range(50):
        q.update(np.array([0]), np.array([below_goal]), np.array([UP]), np.array([1.0]),
                 np.array([WORLD.goal_state]))
    after = q.values([0], [below_goal])[0, UP]
    assert abs(after - 1.0) < abs(before - 1.0) and abs(after - 1.0) < 0.1  # target r, not r + gamma Q(G)
    assert q.updates_per_action[0, UP] == 50


def test_subsets_of_lanes_update_only_themselves():
    q = NeuralQ(WORLD, 3, np.random.default_rng(3), policy=POLICY, inputs="integer")
    before = [w.copy() for w in q.net.weights]
    q.update(np.array([1]), np.array([5]), np.array([0]), np.array([1.0]), np.array([5]))
    assert np.array_equal(q.net.weights[0][0], before[0][0])
    assert np.array_equal(q.net.weights[0][2], before[0][2])
    assert not np.array_equal(q.net.weights[0][1], before[0][1])
    assert q.q.shape == (3, WORLD.n_states, 4) and q.act(np.arange(3), np.array([0, 1, 2])).shape == (3,)


@pytest.mark.slow
def test_the_neural_q_agent_learns_the_maze():
    rng = np.random.default_rng(4)
    model, learner = table_model_neural_q(WORLD, 3, policy=POLICY, gamma=0.9, rng=rng)
    result = run_trials(WORLD, model, learner, n_trials=6, n_hypothetical=10, rng=rng,
                        max_steps_per_trial=3000)
    steps = result["steps"]
    assert np.median(steps[:, -2:]) < 0.3 * np.median(steps[:, 0])


@pytest.mark.parametrize("model", ["table", "perfect", "network"])
@pytest.mark.parametrize("learner", ["table", "network"])
def test_any_model_composes_with_any_q_hat(model, learner):
    m, q = dyna_agent(WORLD, 2, model=model, learner=learner, rng=np.random.default_rng(5),
                      policy=POLICY, gamma=0.9, gain=ConstantGain(0.5))
    assert isinstance(q, TabularQ if learner == "table" else NeuralQ)
    rng = np.random.default_rng(6)
    result = run_trials(WORLD, m, q, n_trials=1, n_hypothetical=5, rng=rng, max_steps_per_trial=50,
                        planning="after_trial" if model == "network" else "every_step")
    assert result["steps"].shape == (2, 1)


def test_bad_compositions_are_errors():
    with pytest.raises(ValueError):
        dyna_agent(WORLD, 1, model="oracle", learner="table", rng=np.random.default_rng(0),
                   policy=POLICY, gamma=0.9, gain=ConstantGain(0.5))
    with pytest.raises(ValueError):
        dyna_agent(WORLD, 1, model="table", learner="table", rng=np.random.default_rng(0),
                   policy=POLICY, gamma=0.9)
    with pytest.raises(ValueError):
        NeuralQ(WORLD, 1, np.random.default_rng(0), policy=POLICY, inputs="gray")


@pytest.mark.slow
def test_cli_compare_prints_the_table(tmp_path, capsys):
    assert cli.main(["compare", "--quick", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "table model / table Q" in out and "report's network model / network Q" in out
    assert (tmp_path / "table_vs_network.json").exists()


def test_settings_can_differ_per_lane():
    """hidden, eta and momentum per lane (a sweep as lanes): a lane's switched-off hidden
    units stay exactly 0 through learning, and each lane keeps its own step size."""
    learner = NeuralQ(WORLD, 3, np.random.default_rng(0), policy=Boltzmann(0.05),
                      hidden=np.array([10, 5, 3]), eta=np.array([0.05, 0.2, 0.05]),
                      momentum=np.array([0.5, 0.0, 0.9]))
    rng = np.random.default_rng(1)
    for _ in range(50):
        s = rng.choice(WORLD.nonterminal_states, 3)
        a = rng.integers(0, 4, 3)
        s2, r, _ = WORLD.step(np.arange(3), s, a, rng)
        learner.update(np.arange(3), s, a, r, s2)
    w_in, w_out = learner.net.weights
    assert (w_in[1, :, 5:] == 0).all() and (w_out[1, 5:] == 0).all() and (w_in[2, :, 3:] == 0).all()
    assert (w_in[0, :, 5:] != 0).any()
    assert learner.net.eta[:, 0, 0].tolist() == [0.05, 0.2, 0.05]


@pytest.mark.parametrize("inputs, hidden", [("binary", [10, 5, 20, 10]), ("integer", 10)])
def test_the_compiled_q_hat_is_the_networks_bit_for_bit(inputs, hidden):
    """``values`` and ``update`` (``neural_q_kernel``) against the network's own forward pass
    and backprop step (``outputs_of``, ``train_lanes``): the same numbers, exactly, with
    lanes of different widths, masked experiences, and lanes that diverge."""
    kw = dict(policy=POLICY, inputs=inputs, hidden=hidden, eta=[0.05, 0.5, 0.2, 0.9],
              momentum=[0.5, 0.9, 0.0, 0.9])
    fast, ref = (NeuralQ(WORLD, 4, np.random.default_rng(5), **kw) for _ in range(2))
    rng = np.random.default_rng(6)
    for _ in range(400):
        lanes = np.sort(rng.choice(4, rng.integers(1, 5), replace=False))
        s, a, s2 = (rng.integers(0, n, len(lanes)) for n in (WORLD.n_states, 4, WORLD.n_states))
        r = 5.0 * (rng.random(len(lanes)) < 0.3)
        mask = rng.random(len(lanes)) < 0.8
        expected = ref.net.outputs_of(lanes, ref._codes[s])[:, :, 0]
        assert np.array_equal(fast.values(lanes, s), expected, equal_nan=True)
        fast.update(lanes, s, a, r, s2, mask=mask)
        l, s, a, r, s2 = lanes[mask], s[mask], a[mask], r[mask], s2[mask]
        if len(l) == 0:
            continue
        future = ref.net.outputs_of(l, ref._codes[s2])[:, :, 0].max(axis=1)
        target = r + ref.gamma * np.where(ref.terminal[s2], 0.0, future)
        ref.net.train_lanes(l, ref._codes[s, a], target[:, None])
    for mine, theirs in zip(fast.net.weights + fast.net.biases + fast.net.weight_steps,
                            ref.net.weights + ref.net.biases + ref.net.weight_steps):
        assert np.array_equal(mine, theirs, equal_nan=True)
    if inputs == "binary":  # a large-eta lane diverged (|Q-hat| huge, or NaN)
        assert not (np.abs(fast.q) < 1e6).all()


def test_a_diverged_q_hat_is_seen_and_stays_diverged():
    """``has_diverged`` per lane: a lane with eta 5 overflows to NaN within a few dozen
    updates and no later update brings it back; the eta 0.05 lane stays finite."""
    q = NeuralQ(WORLD, 2, np.random.default_rng(7), policy=POLICY, eta=[0.05, 5.0], momentum=0.9)
    assert not q.has_diverged(np.arange(2)).any()
    rng = np.random.default_rng(8)
    seen = []
    for _ in range(300):
        s = rng.choice(WORLD.nonterminal_states, 2)
        a = rng.integers(0, 4, 2)
        s2, _, _ = WORLD.step(np.arange(2), s, a, rng)
        q.update(np.arange(2), s, a, np.full(2, 10.0), s2)
        seen.append(q.has_diverged(np.arange(2)))
    seen = np.array(seen)
    first = seen[:, 1].argmax()
    assert seen[:, 1].any() and seen[first:, 1].all() and not seen[:, 0].any()
    assert q.has_diverged(np.array([1])).tolist() == [True]
    assert not np.isfinite(q.q[1]).all() and np.isfinite(q.q[0]).all()


def test_the_loop_stops_a_diverged_lane_and_runs_the_others():
    """A lane whose Q-hat diverged runs no more trials (``stopped``, 0 steps, not
    truncated); the other lanes run every trial, and a diverged lane stopped from the
    start of a call runs none. Without the stop its trials would walk to the limit."""
    rng = np.random.default_rng(9)
    model, learner = table_model_neural_q(WORLD, 2, policy=POLICY, gamma=0.9, rng=rng,
                                          eta=np.array([0.05, 0.05]))
    for arr in learner.net.weights:
        arr[1] = np.nan  # lane 1 has diverged
    result = run_trials(WORLD, model, learner, n_trials=3, n_hypothetical=5, rng=rng,
                        max_steps_per_trial=400)
    assert result["stopped"][1].all() and (result["steps"][1] == 0).all()
    assert not result["truncated"][1].any()
    assert not result["stopped"][0].any() and (result["steps"][0] > 0).all()


def test_a_lane_that_diverges_mid_run_stops_when_its_trial_ends():
    """One call of the loop for 6 trials: the eta 8 lane overflows during its first trial,
    runs it to its end, and runs none of the others; the eta 0.05 lane runs all six."""
    rng = np.random.default_rng(10)
    model, learner = table_model_neural_q(WORLD, 2, policy=POLICY, gamma=0.9, rng=rng,
                                          eta=np.array([0.05, 8.0]), momentum=np.array([0.5, 0.9]))
    result = run_dyna(WORLD, model, learner, n_trials=6, n_hypothetical=5, rng=rng,
                      max_steps_per_trial=300)
    stopped = result.stopped
    assert learner.has_diverged(np.arange(2)).tolist() == [False, True]
    assert stopped[1].any() and not stopped[1, 0]  # it ran its first trial, then stopped
    first = stopped[1].argmax()
    assert stopped[1, first:].all() and (result.steps_per_trial[1, first:] == 0).all()
    assert not stopped[0].any() and (result.steps_per_trial[0] > 0).all()


@pytest.mark.parametrize("temperature", [0.05, 1.0])
def test_the_compiled_choice_draws_what_the_policy_draws(temperature):
    """NeuralQ.act (Q-hat(x, .) and the Boltzmann choice in one compiled call) takes the
    same uniform draws and gives the same actions as Boltzmann.choose on Q-hat(x, .)."""
    import copy

    from dyna_robot.worlds import GridWorld

    world = GridWorld(p=1.0)
    policy = Boltzmann(temperature)
    _, learner = table_model_neural_q(world, 6, policy=policy, gamma=0.9,
                                      rng=np.random.default_rng(3), inputs="binary")
    lanes = np.repeat(np.arange(6), 50)
    states = np.random.default_rng(4).integers(0, world.n_states, len(lanes))
    twin = copy.deepcopy(learner.rng)
    expected = policy.choose(learner.values(lanes, states), twin)
    assert np.array_equal(learner.act(lanes, states), expected)
    assert learner.rng.random() == twin.random()  # the same number of draws taken
    assert len(set(expected.tolist())) > 1  # not one action throughout
