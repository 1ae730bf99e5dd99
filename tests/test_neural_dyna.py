"""The §4 system: the network world model in the Dyna loop, its schedule, its resumability."""

import numpy as np
import pytest

from dyna_robot.report.agents import tabular_dyna_q
from dyna_robot.dyna import run_dyna
from dyna_robot.report.mlp import BackpropNetwork
from dyna_robot.report.neural_dyna import TRAINED_NETWORK, build_agent, run_agent
from dyna_robot.report.neural_model import NeuralWorldModel
from dyna_robot.report.policies import Boltzmann
from dyna_robot.report.policy_map import policy_map_text
from dyna_robot.report.tabular import ConstantGain
from dyna_robot.report.run_by_trial import run_trials
from dyna_robot.worlds import GridWorld

WORLD = GridWorld(bump_reward=-1.0)
COMMON = dict(policy=Boltzmann(0.05), gain=ConstantGain(0.5), gamma=0.9)


def test_the_model_answers_every_pair_with_the_networks_decoded_output():
    model = NeuralWorldModel(WORLD, 3, np.random.default_rng(0))
    s, a = np.repeat(WORLD.nonterminal_states, 4), np.tile(np.arange(4), len(WORLD.nonterminal_states))
    for lane in range(3):
        r, s2, known = model.predict(np.full(len(s), lane), s, a, None)
        assert known.all()
        y, x = np.divmod(s, 9)
        out = model.net(model.rep.encode_inputs(x, y, a)[None].repeat(3, 0))[lane]
        nx, ny, nr = model.rep.decode(x, y, a, out)
        np.testing.assert_array_equal(s2, ny * 9 + nx)
        np.testing.assert_array_equal(r, nr)


def test_after_a_trial_each_transition_is_shown_once_in_order():
    model = NeuralWorldModel(WORLD, 2, np.random.default_rng(1))
    twin = BackpropNetwork(3, (5,), 2, 2, np.random.default_rng(2))
    for mine, theirs in zip(model.net.weights + model.net.biases, twin.weights + twin.biases):
        theirs[...] = mine
    rng = np.random.default_rng(3)
    rows = []
    state = np.array([WORLD.start_state, WORLD.start_state])
    for _ in range(25):
        a = rng.integers(0, 4, 2)
        s2, r, _ = WORLD.step(np.arange(len(state)), state, a, rng)
        model.observe(np.arange(2), state, a, r, s2)
        rows.append((state.copy(), a, r, s2))
        state = s2
    model.end_trial(np.array([0, 1]))
    for s, a, r, s2 in rows:
        y, x = np.divmod(s, 9)
        y2, x2 = np.divmod(s2, 9)
        twin.train_pattern(model.rep.encode_inputs(x, y, a), model.rep.encode_targets(x, y, a, r, x2, y2))
    for mine, theirs in zip(model.net.weights, twin.weights):
        np.testing.assert_allclose(mine, theirs, atol=1e-12)
    assert list(model.stored_transitions()) == [25, 25]


def test_after_trial_planning_happens_between_trials_only():
    rng = np.random.default_rng(4)
    model, learner = tabular_dyna_q(WORLD, 5, model="perfect", start="any_state", rng=rng, **COMMON)
    result = run_dyna(WORLD, model, learner, n_trials=3, n_hypothetical=40, rng=rng,
                      planning="after_trial")
    assert result.hypothetical_updates == 5 * 3 * 40
    # the first trial saw no planning: the same as a run without any
    rng2 = np.random.default_rng(4)
    model2, learner2 = tabular_dyna_q(WORLD, 5, model="perfect", start="any_state", rng=rng2, **COMMON)
    first = run_dyna(WORLD, model2, learner2, n_trials=1, n_hypothetical=0, rng=rng2)
    np.testing.assert_array_equal(result.steps_per_trial[:, 0], first.steps_per_trial[:, 0])
    with pytest.raises(ValueError):
        run_dyna(WORLD, model, learner, n_trials=1, n_hypothetical=1, rng=rng, planning="sometimes")


def test_a_network_trained_to_criterion_learns_the_maze():
    result = run_agent(TRAINED_NETWORK, WORLD, 6, 4, np.random.default_rng(5))
    steps = result["steps"]
    assert np.median(steps[:, -1]) < 0.2 * np.median(steps[:, 0])
    # the model gets some of the maze right that "always moves" gets wrong
    wrong = result["measures"]["wrong"]
    assert wrong[-1].sum() < wrong[0].sum()


@pytest.mark.parametrize("with_file", [True, False])
def test_an_interrupted_run_resumes_without_losing_a_transition(tmp_path, with_file):
    setting = TRAINED_NETWORK  # a model that learns, so a broken restore would show

    def fresh(folder):
        rng = np.random.default_rng(6)
        model, learner = build_agent(setting, WORLD, 3, rng,
                                     experience_path=folder / "exp.csv" if with_file else None)
        return rng, model, learner

    def go(folder, rng, model, learner, fingerprint=None):
        result = run_trials(WORLD, model, learner, n_trials=4, n_hypothetical=200, rng=rng,
                            planning="after_trial", checkpoint=folder / "state.npz",
                            measure=lambda t: {"q": learner.q.copy()}, max_steps_per_trial=400,
                            fingerprint=fingerprint)
        return result, model

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    straight, model_a = go(tmp_path / "a", *fresh(tmp_path / "a"))

    rng, model, learner = fresh(tmp_path / "b")
    calls = {"n": 0}
    observe = model.observe

    def observe_then_crash(*args):
        observe(*args)
        calls["n"] += 1
        if model.trial.min() == 2 and calls["n"] > 5:  # in the middle of trial 3
            raise KeyboardInterrupt

    model.observe = observe_then_crash
    with pytest.raises(KeyboardInterrupt):
        go(tmp_path / "b", rng, model, learner)
    model.close()
    if with_file:  # the interruption also left half a line at the end of the file
        with open(tmp_path / "b" / "exp.csv", "a") as f:
            f.write("2,2,7,3")
    # a new process builds new parts; the saved state and the file restore them
    resumed, model_b = go(tmp_path / "b", *fresh(tmp_path / "b"))
    np.testing.assert_array_equal(straight["steps"], resumed["steps"])
    np.testing.assert_array_equal(straight["measures"]["q"], resumed["measures"]["q"])
    for a, b in zip(model_a.net.weights + model_a.net.weight_steps,
                    model_b.net.weights + model_b.net.weight_steps):
        np.testing.assert_array_equal(a, b)  # weights and momentum
    if with_file:
        assert (tmp_path / "a" / "exp.csv").read_text() == (tmp_path / "b" / "exp.csv").read_text()
    # resuming a finished run changes nothing; another seed's settings are refused
    again, _ = go(tmp_path / "b", *fresh(tmp_path / "b"))
    np.testing.assert_array_equal(again["steps"], straight["steps"])
    with pytest.raises(ValueError, match="other settings"):
        go(tmp_path / "b", *fresh(tmp_path / "b"), fingerprint={"seed": 5})


def test_training_to_criterion_cycles_over_distinct_transitions_and_stops():
    rows = [(1, 0, 0.0, 1), (2, 1, 0.0, 11), (1, 0, 0.0, 1), (3, 2, 0.0, 4)]
    assert NeuralWorldModel._distinct(rows) == [rows[0], rows[1], rows[3]]
    model = NeuralWorldModel(WORLD, 2, np.random.default_rng(8), representation=3, hidden=(20,),
                             training="until", criterion=0.0, max_cycles=200)
    rng = np.random.default_rng(9)
    state = np.full(2, WORLD.start_state)
    for _ in range(30):
        a = rng.integers(0, 4, 2)
        s2, r, _ = WORLD.step(np.arange(len(state)), state, a, rng)
        model.observe(np.arange(2), state, a, r, s2)
        state = np.where(s2 == WORLD.goal_state, WORLD.start_state, s2)
    model.end_trial(np.arange(2))
    # trained until no distinct training transition is answered wrongly
    for lane in range(2):
        for s, a, r, s2 in model._distinct(model._stored_rows[lane]):
            assert model.next_state[lane, s, a] == s2 and model.reward[lane, s, a] == r


def test_bumps_are_counted_per_pair():
    from dyna_robot.report.neural_dyna import bumps_of_last_trial
    model = NeuralWorldModel(WORLD, 1, np.random.default_rng(0))
    s = WORLD.start_state  # LEFT from S (column 0) bumps into the wall
    for _ in range(3):
        model.observe(np.array([0]), np.array([s]), np.array([3]), np.array([-1.0]), np.array([s]))
    model.observe(np.array([0]), np.array([s]), np.array([0]), np.array([0.0]), np.array([s - 9]))
    model.end_trial(np.array([0]))
    bumps = bumps_of_last_trial(WORLD, model)
    assert bumps[0, s, 3] == 3 and bumps.sum() == 3


def test_trials_to_converge_counts_from_one_and_marks_never():
    import importlib.util
    from dyna_robot.infra.registry import EXPERIMENTS_DIR
    spec = importlib.util.spec_from_file_location("f410", EXPERIMENTS_DIR / "fig_4_10_path_length_vs_p.py")
    f410 = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(f410)
    greedy = np.array([[40, np.inf, 20], [16, np.inf, 17], [14, np.inf, 30]])  # (trials, lanes)
    np.testing.assert_array_equal(f410.trials_to_converge(greedy), [2, 4, 2])


def test_policy_map_prints_like_the_report():
    q = np.zeros((WORLD.n_states, 4))
    q[WORLD.start_state, 2] = 1.0  # RIGHT from S
    text = policy_map_text(WORLD, q, Boltzmann(0.05))
    lines = text.splitlines()
    assert len(lines) == 6
    assert lines[2].split()[0] == "100R"  # S is row 2, column 0
    assert lines[0].split()[7] == "##" and lines[0].split()[8] == "G"
    assert lines[5].split()[0] == "*"  # no best action yet


def test_the_table_model_saves_and_restores_its_state():
    rng = np.random.default_rng(7)
    model, learner = tabular_dyna_q(WORLD, 2, start="visited_state", rng=rng, **COMMON)
    run_dyna(WORLD, model, learner, n_trials=1, n_hypothetical=5, rng=rng)
    saved = model.state_dict()
    other, _ = tabular_dyna_q(WORLD, 2, start="visited_state", rng=rng, **COMMON)
    other.load_state_dict(saved)
    for k, v in other.state_dict().items():
        np.testing.assert_array_equal(v, saved[k])


def test_cyclic_training_on_every_stored_row_keeps_the_repeats():
    """rows="all" cycles over every stored tuple as the report stores them (repeats are the
    majority vote of noisy outcomes); "distinct" over each distinct tuple once."""
    rows = [(1, 0, 0.0, 1), (1, 0, 0.0, 2), (1, 0, 0.0, 2), (1, 0, 0.0, 2)]
    every = NeuralWorldModel(WORLD, 1, np.random.default_rng(0), training="until", rows="all")
    distinct = NeuralWorldModel(WORLD, 1, np.random.default_rng(0), training="until", rows="distinct")
    assert every._rows_to_cycle(rows) == rows
    assert distinct._rows_to_cycle(rows) == [rows[0], rows[1]]
    with pytest.raises(ValueError, match="rows"):
        NeuralWorldModel(WORLD, 1, np.random.default_rng(0), rows="some")


@pytest.mark.parametrize("settings, stopped", [
    (dict(criterion=0.0, max_cycles=3), "cap"),
    (dict(criterion=0.0, max_cycles=400, patience=2, min_gain=1.0), "plateau"),
    (dict(criterion=1.0, max_cycles=400), "criterion")])
def test_the_training_log_says_what_ended_each_cyclic_training(settings, stopped):
    model = NeuralWorldModel(WORLD, 2, np.random.default_rng(3), training="until", rows="all",
                             **settings)
    rng = np.random.default_rng(4)
    state = np.full(2, WORLD.start_state)
    for _ in range(40):
        a = rng.integers(0, 4, 2)
        s2, r, _ = WORLD.step(np.arange(2), state, a, rng)
        model.observe(np.arange(2), state, a, r, s2)
        state = s2
    model.end_trial(np.arange(2))
    (entry,) = model.training_log
    assert list(entry["lanes"]) == [0, 1] and list(entry["stopped_by"]) == [stopped] * 2
    # plateau: the first cycle sets the best miss, then 2 cycles without a fall of min_gain
    # (1.0: never); criterion 1.0: met after the first cycle; cap: max_cycles
    expected = {"cap": 3, "plateau": 3, "criterion": 1}[stopped]
    assert list(entry["cycles"]) == [expected] * 2
    restored = NeuralWorldModel(WORLD, 2, np.random.default_rng(3), training="until", rows="all",
                                **settings)
    restored.load_state_dict(model.state_dict())
    assert restored.training_log[0]["stopped_by"].tolist() == [stopped] * 2


def test_representation_1_trains_to_criterion_with_its_own_rounding():
    """Representation 1's analog outputs round to grid values, so its cyclic training runs
    the numpy loop (_train_until_numpy), with the same stopping rules as the compiled one:
    a cap stops it after max_cycles, and the log says so."""
    model = NeuralWorldModel(WORLD, 2, np.random.default_rng(3), representation=1,
                             training="until", criterion=0.0, max_cycles=4)
    rng = np.random.default_rng(4)
    state = np.full(2, WORLD.start_state)
    for _ in range(30):
        a = rng.integers(0, 4, 2)
        s2, r, _ = WORLD.step(np.arange(2), state, a, rng)
        model.observe(np.arange(2), state, a, r, s2)
        state = s2
    before = [w.copy() for w in model.net.weights]
    model.end_trial(np.arange(2))
    (entry,) = model.training_log
    assert list(entry["cycles"]) == [4, 4] and list(entry["stopped_by"]) == ["cap", "cap"]
    assert any(not np.array_equal(b, w) for b, w in zip(before, model.net.weights))
