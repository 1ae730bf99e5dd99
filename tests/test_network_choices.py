"""The choices the report leaves open about its network: each option changes what it
should, the defaults change nothing, and the sensitivity script writes its record."""

import json

import numpy as np
import pytest

from dyna_robot.infra.registry import all_experiments, experiment_module, load_experiment
from dyna_robot.infra.experiment import INCONCLUSIVE, NOT_REPRODUCED, REPRODUCED, main
from dyna_robot.report.encodings import Representation
from dyna_robot.report.mlp import BackpropNetwork
from dyna_robot.report.model_fitting import NetworkSetting, fit_networks
from dyna_robot.report.neural_model import NeuralWorldModel
from dyna_robot.worlds import GridWorld

WORLD = GridWorld(bump_reward=-1.0)
CHOICES = experiment_module("network_choices")


def error(net, x, t):
    return 0.5 * ((net(x[:, None, :])[:, 0, :] - t) ** 2).sum(axis=1)


# -- the unit function --------------------------------------------------------------------

def test_a_logistic_unit_answers_in_zero_one_and_tanh_in_minus_one_one():
    rng = np.random.default_rng(0)
    x = rng.uniform(-3, 3, (2, 50, 3))
    logistic = BackpropNetwork(3, (5,), 2, 2, np.random.default_rng(1), units="logistic")
    tanh = BackpropNetwork(3, (5,), 2, 2, np.random.default_rng(1))
    for a in logistic.forward(x)[1:]:
        assert ((a > 0) & (a < 1)).all()
    assert (tanh(x) < 0).any()  # the same weights under tanh reach below 0
    # the logistic sigmoid is tanh rescaled: sigma(z) = (1 + tanh(z / 2)) / 2
    z = x[0, :, :1] @ np.ones((1, 1))
    net = BackpropNetwork(1, (1,), 1, 1, np.random.default_rng(2), units="logistic",
                          linear_outputs=True)
    net.weights[0][...] = 1.0
    net.biases[0][...] = 0.0
    hidden = net.forward(z[None])[1][0]
    np.testing.assert_allclose(hidden, (1 + np.tanh(z / 2)) / 2, atol=1e-12)


@pytest.mark.parametrize("hidden, linear", [((4,), False), ((4,), True), ((3, 4), False)])
def test_a_logistic_step_without_momentum_follows_the_error_gradient(hidden, linear):
    rng = np.random.default_rng(0)
    net = BackpropNetwork(3, hidden, 2, 2, rng, eta=0.1, momentum=0.0, linear_outputs=linear,
                          units="logistic")
    x, t = rng.uniform(-1, 1, (2, 3)), rng.choice([0.0, 1.0], (2, 2))
    numeric = []
    for params in (net.weights, net.biases):
        for p in params:
            g = np.zeros_like(p)
            for idx in np.ndindex(p.shape):
                old = p[idx]
                p[idx] = old + 1e-6
                up = error(net, x, t)[idx[0]]
                p[idx] = old - 1e-6
                down = error(net, x, t)[idx[0]]
                p[idx] = old
                g[idx] = (up - down) / 2e-6
            numeric.append(g)
    before = [p.copy() for p in net.weights + net.biases]
    net.train_pattern(x, t)
    for b, a, g in zip(before, net.weights + net.biases, numeric):
        np.testing.assert_allclose(a - b, -0.1 * g, atol=1e-8)


def test_the_compiled_kernel_learns_what_the_numpy_reference_learns_per_lane_units():
    rng = np.random.default_rng(3)
    units = ["logistic", "tanh", "logistic"]
    nets = [BackpropNetwork(3, (5,), 2, 3, np.random.default_rng(4), units=units)
            for _ in range(2)]
    x = rng.uniform(-1, 1, (3, 80, 3))
    t = np.where(rng.uniform(size=(3, 80, 2)) > 0.5, 1.0, 0.0)
    t[1] = 2 * t[1] - 1  # the tanh lane's targets are -1 / +1
    for p in range(80):
        nets[0].train_pattern(x[:, p], t[:, p])
        nets[1].train_pattern_numpy(x[:, p], t[:, p])
    for a, b in zip(nets[0].weights + nets[0].biases, nets[1].weights + nets[1].biases):
        np.testing.assert_allclose(a, b, atol=1e-10)
    np.testing.assert_allclose(nets[0].outputs_of([0, 1, 2], x), nets[0](x), atol=1e-12)


def test_cyclic_training_of_logistic_units_rounds_at_one_half():
    rng = np.random.default_rng(5)
    x = rng.uniform(0, 1, (1, 40, 3))
    t = np.stack([x[0, :, 0] > 0.5, x[0, :, 1] > 0.3], axis=1)[None].astype(float)  # 0 / 1
    net = BackpropNetwork(3, (5,), 2, 1, np.random.default_rng(6), eta=0.5, units="logistic")
    cycles, stopped = net.train_until(x, t, [40], max_cycles=2000, criterion=0.05)
    miss = ((net(x) > 0.5) != (t > 0.5)).any(axis=2).mean()
    assert miss <= 0.05 < 1.0 and cycles[0] < 2000
    for bad in (2 * t - 1, np.full_like(t, 0.5)):  # -1 and 0.5 are no logistic targets
        with pytest.raises(ValueError, match="logistic"):
            net.train_until(x, bad, [40], max_cycles=2, criterion=0.0)
    with pytest.raises(ValueError, match="units"):
        BackpropNetwork(3, (5,), 2, 1, rng, units="relu")


@pytest.mark.parametrize("units, low, high", [("tanh", -1.0, 1.0), ("logistic", 0.0, 1.0),
                                               ("logistic_0.1_0.9", 0.1, 0.9)])
@pytest.mark.parametrize("number", [2, 3, 4])
def test_binary_targets_take_the_units_values_and_round_at_its_midpoint(units, low, high, number):
    rep = Representation(number, units=units)
    s = WORLD.nonterminal_states.repeat(4)
    a = np.tile(np.arange(4), len(WORLD.nonterminal_states))
    y, x = np.divmod(s, 9)
    s2, r = WORLD.next_state[s, a], WORLD.reward[s, a]
    y2, x2 = np.divmod(s2, 9)
    targets = rep.encode_targets(x, y, a, r, x2, y2)
    assert set(np.unique(targets)) == {low, high}
    mid = 0.0 if units == "tanh" else 0.5
    nudged = np.where(targets == high, mid + 0.01, mid - 0.01)  # just on the right side
    np.testing.assert_array_equal(rep.round_outputs(nudged), targets)
    dx, dy, dr = rep.decode(x, y, a, nudged)
    np.testing.assert_array_equal(dy * 9 + dx, s2)
    np.testing.assert_array_equal(dr, r)
    if number in (2, 3):  # binary inputs stay -1 / +1 under every unit function
        assert set(np.unique(rep.encode_inputs(x, y, a))) == {-1.0, 1.0}


# -- the analog inputs' scale ---------------------------------------------------------------

@pytest.mark.parametrize("scale, low, high", [("unit", 0.0, 1.0), ("bipolar", -1.0, 1.0),
                                               ("raw", 0.0, None)])
@pytest.mark.parametrize("number", [1, 4])
def test_analog_inputs_span_their_scale(scale, low, high, number):
    rep = Representation(number, input_scale=scale)
    cells = np.arange(54)
    y, x = np.divmod(cells, 9)
    for action in range(4):
        inputs = rep.encode_inputs(x, y, np.full(54, action))
        assert inputs.min(axis=0)[:2].tolist() == [low, low]
        if high is None:  # raw: the cell's indices and the action as they are
            np.testing.assert_array_equal(inputs, np.stack([x, y, np.full(54, action)], 1))
        else:
            assert inputs.max(axis=0)[:2].tolist() == [high, high]
            assert inputs[0, 2] == low + (high - low) * action / 3
    with pytest.raises(ValueError, match="input_scale"):
        Representation(4, input_scale="log")


# -- the initial weights ------------------------------------------------------------------

@pytest.mark.parametrize("init_range", [0.1, 0.5, 1.0])
def test_initial_weights_lie_in_their_range_and_fill_it(init_range):
    net = BackpropNetwork(9, (30,), 2, 20, np.random.default_rng(7), init_range=init_range)
    params = np.concatenate([p.ravel() for p in net.weights + net.biases])
    assert np.abs(params).max() <= init_range
    assert np.abs(params).max() > 0.95 * init_range
    with pytest.raises(ValueError, match="init_range"):
        BackpropNetwork(3, (5,), 2, 1, np.random.default_rng(0), init_range=0.0)


def test_the_default_draws_the_weights_it_always_drew():
    net = BackpropNetwork(3, (5,), 2, 4, np.random.default_rng(8))
    rng = np.random.default_rng(8)
    for w, b in zip(net.weights, net.biases):
        np.testing.assert_array_equal(w, rng.uniform(-0.5, 0.5, w.shape))
        np.testing.assert_array_equal(b, rng.uniform(-0.5, 0.5, b.shape))


# -- momentum between trainings ------------------------------------------------------------

def test_reset_momentum_zeroes_the_steps():
    rng = np.random.default_rng(9)
    net = BackpropNetwork(3, (5,), 2, 2, rng)
    net.train_pattern(rng.uniform(size=(2, 3)), np.ones((2, 2)))
    assert all(np.abs(s).sum() > 0 for s in net.weight_steps + net.bias_steps)
    net.reset_momentum()
    assert all(not s.any() for s in net.weight_steps + net.bias_steps)


def _walk(model, n, seed):
    rng = np.random.default_rng(seed)
    state = np.full(2, WORLD.start_state)
    for _ in range(n):
        a = rng.integers(0, 4, 2)
        s2, r, _ = WORLD.step(np.arange(2), state, a, rng)
        model.observe(np.arange(2), state, a, r, s2)
        state = s2
    model.end_trial(np.arange(2))


@pytest.mark.parametrize("training", ["once", "until"])
def test_momentum_is_kept_between_trainings_by_default_and_reset_on_request(training):
    models = {how: NeuralWorldModel(WORLD, 2, np.random.default_rng(10), training=training,
                                    momentum_between=how, criterion=0.0, max_cycles=3)
              for how in ("kept", "reset")}
    steps = {}
    for how, model in models.items():
        _walk(model, 30, 11)  # the first training: no earlier momentum either way
        steps[how] = [s.copy() for s in model.net.weight_steps]
    for a, b in zip(steps["kept"], steps["reset"]):
        np.testing.assert_array_equal(a, b)
    # a twin that zeroes the momentum by hand before the second training learns as "reset"
    twin = NeuralWorldModel(WORLD, 2, np.random.default_rng(10), training=training,
                            criterion=0.0, max_cycles=3)
    _walk(twin, 30, 11)
    twin.net.reset_momentum()
    for model in (*models.values(), twin):
        _walk(model, 20, 12)
    for a, b in zip(models["reset"].net.weights, twin.net.weights):
        np.testing.assert_array_equal(a, b)
    assert not all(np.array_equal(a, b) for a, b in zip(models["kept"].net.weights,
                                                         models["reset"].net.weights))
    with pytest.raises(ValueError, match="momentum_between"):
        NeuralWorldModel(WORLD, 1, np.random.default_rng(0), momentum_between="decayed")


# -- the options reach the model and the fit -----------------------------------------------

def test_the_world_model_and_the_fit_use_the_options():
    model = NeuralWorldModel(WORLD, 2, np.random.default_rng(0), units="logistic",
                             input_scale="raw", init_range=0.1)
    assert model.net.logistic.all() and model.rep.high == 1.0 and model.rep.low == 0.0
    assert np.abs(model.net.weights[0]).max() <= 0.1
    assert model._pair_inputs.max() == 8.0  # raw column index
    settings = [NetworkSetting(label="default"), NetworkSetting(units="logistic", label="logistic"),
                NetworkSetting(init_range=0.1, label="small")]
    curves = fit_networks(settings, 2, 3, np.random.default_rng(0))
    assert np.isfinite(curves.test_err).all() and (curves.saturation <= 1).all()
    assert curves.weight_rms[2, :, 0].max() < 0.1 < curves.weight_rms[0, :, 0].min()


# -- the script ---------------------------------------------------------------------------

def _table(verdicts):
    """A sensitivity table where the default's verdicts are all "not reproduced" and the
    settings' are ``verdicts`` (choice -> {value: [4 verdicts]}, one schedule pair)."""
    wrong = {"value": 0.2, "interval": [0.19, 0.21], "n": 10}
    base = {s: {"claims": {c: {"verdict": NOT_REPRODUCED, "value": 0.1, "interval": [0, 0.2]}
                           for c in CHOICES.CLAIMS}, "model wrong after trial 1": wrong}
            for s in CHOICES.SCHEDULES}
    table = {None: {None: base}}
    for choice, (_, values) in CHOICES.CHOICES.items():
        table[choice] = {}
        for value, _ in values[1:]:
            got = verdicts.get(choice, {}).get(value, [NOT_REPRODUCED] * 4)
            table[choice][value] = {s: {"claims": {
                c: {"verdict": v, "value": 0.5, "interval": [0.4, 0.6],
                    "differs from default": CHOICES.verdict_change(NOT_REPRODUCED, v)}
                for c, v in zip(CHOICES.CLAIMS, got)}, "model wrong after trial 1": wrong}
                for s in CHOICES.SCHEDULES}
    return table


def test_a_choice_matters_where_a_verdict_changes_decisively():
    table = _table({"unit function": {"logistic": [REPRODUCED] + [NOT_REPRODUCED] * 3},
                    "initial weights": {0.1: [INCONCLUSIVE] + [NOT_REPRODUCED] * 3}})
    got = {c: CHOICES.does_not_depend_on(c, table) for c in CHOICES.CHOICES}
    assert got["unit function"]["verdict"] == NOT_REPRODUCED
    assert "oblivious not reproduced -> reproduced" in got["unit function"]["evidence"]
    assert "the model after trial 1 wrong on 0.20 -> 0.20" in got["unit function"]["evidence"]
    assert got["initial weights"]["verdict"] == INCONCLUSIVE
    assert got["analog input scaling"]["verdict"] == REPRODUCED
    assert all(c["role"] == "ours" and c["value"] == (c["verdict"] == NOT_REPRODUCED) * 2
               for c in got.values())
    assert CHOICES.verdict_change("partly", "not reproduced") == "decisive"
    assert CHOICES.verdict_change("inconclusive", "reproduced") == "undecided"


def test_the_script_is_outside_reproduce_and_listed():
    experiment = load_experiment("network_choices")
    assert experiment.group == "sensitivity"
    assert "network_choices" in [e.name for e in all_experiments()]
    assert "network_choices" not in [e.name for e in all_experiments() if e.group == "report"]


@pytest.mark.slow  # several seconds: the full suite runs it
def test_quick_run_writes_png_and_json_with_its_sensitivity_block(tmp_path):
    assert main(load_experiment("network_choices"), ["--quick", "--runs", "3", "--seeds", "2",
                                                     "--cycles", "3", "--out", str(tmp_path)]) == 0
    record = json.loads((tmp_path / "network_choices.json").read_text())
    assert (tmp_path / "network_choices.png").stat().st_size > 5000
    assert len(record["claims"]) == len(CHOICES.CHOICES)
    assert all(c["role"] == "ours" and c["verdict"] in (REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE)
               for c in record["claims"])
    ablations = record["ablations"].values()
    assert len(ablations) == 2
    assert all(a["runs"] == 2 and list(a["claims"]) == list(CHOICES.CLAIMS) for a in ablations)
    block = record["sensitivity"]
    assert set(block["choices"]) == set(CHOICES.CHOICES)
    for choice, (_, values) in CHOICES.CHOICES.items():
        settings = block["choices"][choice]["settings"]
        assert [str(v) for v, _ in values] == list(settings)
        for s in settings.values():
            for schedule in CHOICES.SCHEDULES:
                claims = s["schedules"][schedule]["claims"]
                assert list(claims) == list(CHOICES.CLAIMS)
                for c in claims.values():
                    assert c["n"] >= 1 and "differs from default" in c
            fit = s["fig_4_1"]
            if choice == "momentum between trainings" and not s["default"]:
                assert "not applicable" in fit
            else:
                m = fit["rep. 4 test miss"]
                assert m["interval"][0] <= m["value"] <= m["interval"][1] and m["n"] == 2
