"""The report's §4 system, shared by the §4.3 experiments: lookup-table Q-hat, a world
model (network or table), and the schedule of §4 (real trial -> train -> plan).

Three agents, all in the one loop (``dyna.run_dyna`` via ``run_by_trial.run_trials``), with
the same Q-hat, policy, gain and planning budget; only the world model differs:

* ``REPORT_NETWORK``: the report's final network (§4.2: representation 4, 5 hidden units,
  ETA 0.05, MOM 0.5), each real transition shown once after its trial (§4);
* ``TRAINED_NETWORK``: a network that can fit its data, for contrast -- representation 3
  (binary inputs, which Fig. 4.1 shows fit the training set far better), 30 hidden units,
  and the option of §4: every stored transition "shown to the network cyclically until
  some error criteria is met" (train miss <= 2%, at most 20 cycles per trial: with noisy
  outcomes the 2% cannot be met, and the cap ends most trainings; the JSONs count them);
* ``REPORT_NETWORK_S4``: the report's network under the report's own §4 procedure (below);
* ``LOOKUP_TABLE``: the lookup-table model of §3, planning from visited states.

DEVIATION (the report is silent on all of these): gamma 0.9, gain 0.5, Boltzmann
temperature 0.05 (as in our Fig. 3); N = 2000 hypothetical experiences in each planning
phase; a trial is cut off after 3000 real steps (recorded as truncated).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .agents import neural_model_dyna_q, tabular_dyna_q
from .evaluation import greedy_path_lengths
from .neural_model import NeuralWorldModel
from .policies import Boltzmann
from .tabular import ConstantGain
from .run_by_trial import run_trials

GAMMA, BETA, TEMPERATURE = 0.9, 0.5, 0.05
N_PLANNING = 2000
MAX_STEPS = 3000
POLICY = Boltzmann(TEMPERATURE)


@dataclass(frozen=True)
class AgentSetting:
    label: str
    short: str  # for figure titles
    model: str  # "network" or "table"
    representation: int = 4
    hidden: tuple[int, ...] = (5,)
    training: str = "once"
    criterion: float = 0.02
    max_cycles: int = 20
    rows: str = "all"  # what cyclic training shows: every stored tuple (§4), or the distinct ones
    patience: int | None = None  # cycles without a fall of the training miss before it stops
    min_gain: float = 0.005  # the fall (a share of the rows) that counts for ``patience``
    eta: float = 0.05  # the report's ETA and MOM (§4.2, final design)
    momentum: float = 0.5
    # what the report leaves open (``neural_model.NeuralWorldModel``), the package's choices:
    # DEVIATION: tanh units with -1/+1 targets, analog inputs in [0, 1], initial weights
    # uniform in +-0.5, the momentum term kept from one training to the next
    units: str = "tanh"
    input_scale: str = "unit"
    init_range: float = 0.5
    momentum_between: str = "kept"


REPORT_NETWORK = AgentSetting("network, report's design (rep. 4, 5 hidden, each sample once)",
                              "report's network", "network")
# DEVIATION: the cap of 20 cycles is ours (a budget); the JSONs say how often it decided
TRAINED_NETWORK = AgentSetting("network trained to criterion (rep. 3, 30 hidden, every stored "
                               "tuple cyclically, at most 20 cycles)",
                               "network to criterion", "network", representation=3, hidden=(30,),
                               training="until")
LOOKUP_TABLE = AgentSetting("lookup-table model", "lookup table", "table")
# The report's network under the report's own §4 procedure: the stored tuples "are shown
# to the network cyclically until some error criteria is met" -- every stored tuple,
# repeats included, in the stored order. The criterion (the report names none): a
# training miss of at most 2%, or no fall of 0.2 points in 100 cycles; the cap of 1000
# cycles is there so a run ends, and the JSONs report how often each of the three ended a
# training (in the §4.3 world the cap never did).
REPORT_NETWORK_S4 = AgentSetting(
    "network, report's design, report's §4 procedure (rep. 4, 5 hidden, every stored tuple "
    "cyclically until the error criterion)", "report's network, §4 procedure", "network",
    training="until", rows="all", criterion=0.02, max_cycles=1000, patience=100, min_gain=0.002)


def is_ours(agent: AgentSetting) -> bool:
    """The network trained to criterion (rep. 3, 30 hidden) is the package's contrast
    network: the report never ran it, so a claim about it is ours (``role="ours"``) and
    lifts no verdict on the report."""
    return agent.label == TRAINED_NETWORK.label


def build_agent(setting: AgentSetting, world, n_lanes: int, rng: np.random.Generator,
                experience_path=None):
    """(model, learner) of one agent for ``n_lanes`` independent runs."""
    common = dict(policy=POLICY, gain=ConstantGain(BETA), gamma=GAMMA, rng=rng)
    if setting.model == "table":
        return tabular_dyna_q(world, n_lanes, start="visited_state", **common)
    model, learner = neural_model_dyna_q(
        world, n_lanes, representation=setting.representation, hidden=setting.hidden,
        eta=setting.eta, momentum=setting.momentum, training=setting.training,
        criterion=setting.criterion, max_cycles=setting.max_cycles, rows=setting.rows,
        patience=setting.patience, min_gain=setting.min_gain, experience_path=experience_path,
        units=setting.units, input_scale=setting.input_scale, init_range=setting.init_range,
        momentum_between=setting.momentum_between, **common)
    return model, learner


def bumps_of_last_trial(world, model) -> np.ndarray:
    """Int (lanes, states, actions): how many times the robot bumped into a wall or an
    obstacle at each pair during the trial that just ended (from the stored transitions)."""
    bumps = np.zeros(model.next_state.shape, dtype=np.int64)
    for lane, rows in enumerate(model.last_trial_rows):  # (x, a, r, x') rows, floats
        if len(rows):
            s, a, r = rows[:, 0].astype(int), rows[:, 1].astype(int), rows[:, 2]
            hit = r < 0
            np.add.at(bumps[lane], (s[hit], a[hit]), 1)
    return bumps


def training_stops(training_log: list[dict], lanes=None) -> dict:
    """What ended the cyclic trainings of a network model (criterion, plateau, cap), how
    many there were, and the cycles they took (median, max); ``lanes``: only theirs."""
    keep = [np.ones(len(e["lanes"]), dtype=bool) if lanes is None else np.isin(e["lanes"], lanes)
            for e in training_log]
    stopped = np.concatenate([e["stopped_by"][k] for e, k in zip(training_log, keep)] or [[]])
    cycles = np.concatenate([e["cycles"][k] for e, k in zip(training_log, keep)] or [[]])
    cycles = cycles if len(cycles) else np.array([0])
    return {"trainings": int(len(stopped)),
            **{rule: int((stopped == rule).sum()) for rule in ("criterion", "plateau", "cap")},
            "median_cycles": float(np.median(cycles)), "max_cycles_used": int(cycles.max())}


def run_agent(setting: AgentSetting, world, n_lanes: int, n_trials: int, rng: np.random.Generator,
              *, checkpoint=None, experience_path=None, fingerprint=None, progress=None) -> dict:
    """Run one agent; after each trial record the greedy path (in the real world), Q-hat,
    and for network models the model's wrong answers (also before trial 1) and where the
    robot bumped."""
    model, learner = build_agent(setting, world, n_lanes, rng, experience_path)
    untrained_wrong = model.wrong_answers() if setting.model == "network" else None

    def measure(trial):
        out = {"greedy_path": greedy_path_lengths(world, learner.greedy_actions()),
               "q": learner.q.copy()}
        if setting.model == "network":
            out.update(wrong=model.wrong_answers(), wrong_share=model.error_rate(),
                       bumps=bumps_of_last_trial(world, model),
                       stored=model.stored_transitions(), untrained_wrong=untrained_wrong)
        return out

    result = run_trials(world, model, learner, n_trials=n_trials, n_hypothetical=N_PLANNING,
                        rng=rng, planning="after_trial", max_steps_per_trial=MAX_STEPS,
                        measure=measure, checkpoint=checkpoint, progress=progress,
                        fingerprint={"agent": vars(setting), "lanes": n_lanes,
                                     "p": np.asarray(world.p).tolist(),
                                     **(fingerprint or {})})
    if setting.model == "network" and setting.training == "until":
        result["training_stops"] = training_stops(model.training_log)
        result["training_log"] = model.training_log
    if isinstance(model, NeuralWorldModel):  # the experience file is closed (the table has none)
        model.close()
    return result


# The names of the network's choices the report leaves open, as
# ``experiments/network_choices.py`` measures them, and how each setting reads.
_UNITS = {"tanh": "tanh units, targets -1/+1", "logistic": "logistic units, targets 0/1",
          "logistic_0.1_0.9": "logistic units, targets 0.1/0.9"}
_INPUTS = {"unit": "analog inputs in [0, 1]", "bipolar": "analog inputs in [-1, 1]",
           "raw": "the raw cell indices"}


def choices_text(units: str, input_scale: str, init_range: float,
                 momentum_between: str | None = None) -> dict[str, str]:
    """The settings of the network's choices the report leaves open, as a claim names them
    (``momentum_between``: only where the network is trained more than once)."""
    out = {"unit function": _UNITS.get(units, units),
           "analog input scaling": _INPUTS.get(input_scale, input_scale),
           "initial weights": f"uniform in +-{init_range:g}"}
    if momentum_between is not None:
        out["momentum between trainings"] = momentum_between
    return out


def unreported_choices(setting: AgentSetting) -> dict[str, str] | None:
    """What a network agent's verdicts rest on beyond the report's words: the package's
    setting of each choice the report leaves open (None for the lookup-table model). A
    claim about the agent carries it, so its verdict is never called the report's network's
    without naming them."""
    if setting.model != "network":
        return None
    return choices_text(setting.units, setting.input_scale, setting.init_range,
                        setting.momentum_between)


def naming_choices(setting: AgentSetting, claims: list[dict]) -> list[dict]:
    """``claims`` about the agent ``setting``, each marked with its ``unreported_choices``."""
    choices = unreported_choices(setting)
    if choices is not None:
        for c in claims:
            c["unreported_choices"] = choices
    return claims
