"""Agents as compositions of parts: a learner (Q-hat and its policy) and a world model.

Every agent runs in the one loop of ``dyna.run_dyna``; what differs is what is plugged in.
"""

from __future__ import annotations

import numpy as np

from .boltzmann_model import BoltzmannWorldModel
from .neural_model import NeuralWorldModel
from .neural_q import NeuralQ
from .table_model import PerfectModel, TableModel
from .tabular import TabularQ

# The Fig. 3 agent's settings (``experiments/fig_3_lookup_table.py``; ``sec_1_policy.py``
# runs the same agent). DEVIATION: the report gives none of these for Fig. 3. gamma = 0.9 is
# its only gamma (§5); temperature 0.05 is ours (the printed formula, temperature 1, learns
# little); N in {0, 5, 50} as Sutton & Barto's Fig. 8.2.
FIG_3_PLANNING_STEPS = (0, 5, 50)
FIG_3_GAMMA, FIG_3_BETA, FIG_3_TEMPERATURE = 0.9, 0.5, 0.05


def tabular_dyna_q(world, n_lanes: int, *, policy, gain, gamma: float,
                   rng: np.random.Generator, model: str = "table",
                   start: str = "visited_pair", stochastic_model: bool | None = None):
    """Lookup-table Q-hat with a lookup-table (or perfect) world model (report §3).

    ``model``: "table" (learned by trial and error) or "perfect" (the world itself).
    ``start``: where hypothetical experiences start (``table_model.START_RULES``).
    ``stochastic_model``: count outcomes instead of keeping the last one; by default
    exactly when the world is stochastic (P < 1).
    Returns ``(model, learner)`` for ``run_dyna``.
    """
    learner = TabularQ(n_lanes, world.n_states, world.n_actions, gamma=gamma, gain=gain,
                       policy=policy, rng=rng)
    if model == "perfect":
        return PerfectModel(world, n_lanes, start=start), learner
    if model != "table":
        raise ValueError(f"model must be 'table' or 'perfect', got {model!r}")
    if stochastic_model is None:
        stochastic_model = bool(np.any(np.asarray(world.p) < 1.0))
    return TableModel(n_lanes, world.n_states, world.n_actions, stochastic=stochastic_model,
                      start=start, candidate_states=world.nonterminal_states), learner


def neural_model_dyna_q(world, n_lanes: int, *, policy, gain, gamma: float,
                        rng: np.random.Generator, representation: int = 4, hidden=(5,),
                        eta: float = 0.05, momentum: float = 0.5, training: str = "once",
                        criterion: float = 0.0, max_cycles: int = 50, rows: str = "all",
                        patience: int | None = None, min_gain: float = 0.005, experience_path=None,
                        units: str = "tanh", input_scale: str = "unit", init_range: float = 0.5,
                        momentum_between: str = "kept"):
    """Lookup-table Q-hat with the neural-network world model of report §4.

    The network (``neural_model.NeuralWorldModel``) learns between trials from the
    experience file; run it with ``planning="after_trial"`` for the report's schedule.
    ``units``, ``input_scale``, ``init_range``, ``momentum_between``: the choices the
    report leaves open (``NeuralWorldModel``); the defaults are the package's.
    Returns ``(model, learner)`` for ``run_dyna`` / ``run_by_trial.run_trials``.
    """
    return dyna_agent(world, n_lanes, model="network", learner="table", rng=rng, policy=policy,
                      gamma=gamma, gain=gain,
                      network_model=dict(representation=representation, hidden=hidden, eta=eta,
                                         momentum=momentum, training=training, criterion=criterion,
                                         max_cycles=max_cycles, rows=rows, patience=patience,
                                         min_gain=min_gain, experience_path=experience_path,
                                         units=units, input_scale=input_scale,
                                         init_range=init_range,
                                         momentum_between=momentum_between))


def table_model_neural_q(world, n_lanes: int, *, policy, gamma: float, rng: np.random.Generator,
                         start: str = "visited_state", hidden: int = 10, eta: float = 0.05,
                         momentum: float = 0.5, inputs: str = "binary"):
    """The §5 agent: Q-hat a network (``neural_q.NeuralQ``), the world model a lookup table."""
    return dyna_agent(world, n_lanes, model="table", learner="network", rng=rng, policy=policy,
                      gamma=gamma, start=start,
                      network_q=dict(hidden=hidden, eta=eta, momentum=momentum, inputs=inputs))


def boltzmann_model_dyna_q(world, n_lanes: int, *, policy, gain, gamma: float,
                           rng: np.random.Generator, **machine):
    """Lookup-table Q-hat with the Boltzmann-machine world model of report §6's future
    work (``boltzmann_model.BoltzmannWorldModel``; ``machine``: its keyword arguments).
    Like the §4 network it learns between trials: run it with ``planning="after_trial"``.
    Returns ``(model, learner)`` for ``run_dyna`` / ``run_by_trial.run_trials``."""
    return dyna_agent(world, n_lanes, model="boltzmann", learner="table", rng=rng, policy=policy,
                      gamma=gamma, gain=gain, boltzmann_model=machine)


MODELS = ("table", "perfect", "network", "boltzmann")
LEARNERS = ("table", "network")


def dyna_agent(world, n_lanes: int, *, model: str, learner: str, rng: np.random.Generator,
               policy, gamma: float, gain=None, start: str = "visited_state",
               network_model: dict | None = None, network_q: dict | None = None,
               boltzmann_model: dict | None = None):
    """Any world model with any Q-hat: the four agents of the table-against-network
    comparison are ``dyna_agent(model=m, learner=l)`` for m, l in table/network.

    ``gain`` is the lookup table's beta (``tabular.ConstantGain``); ``network_model`` and
    ``network_q`` are keyword arguments of ``NeuralWorldModel`` and ``NeuralQ``,
    ``boltzmann_model`` of ``BoltzmannWorldModel`` (report §6's future work).
    """
    if model not in MODELS or learner not in LEARNERS:
        raise ValueError(f"model must be one of {MODELS} and learner one of {LEARNERS}, "
                         f"got {model!r}, {learner!r}")
    if learner == "table":
        if gain is None:
            raise ValueError("a lookup-table Q-hat needs a gain (e.g. ConstantGain(0.5))")
        q = TabularQ(n_lanes, world.n_states, world.n_actions, gamma=gamma, gain=gain,
                     policy=policy, rng=rng)
    else:
        q = NeuralQ(world, n_lanes, rng, policy=policy, gamma=gamma, **(network_q or {}))
    if model == "network":
        m = NeuralWorldModel(world, n_lanes, rng, **(network_model or {}))
    elif model == "boltzmann":
        m = BoltzmannWorldModel(world, n_lanes, rng, **(boltzmann_model or {}))
    elif model == "perfect":
        m = PerfectModel(world, n_lanes, start="any_state")
    else:
        m = TableModel(n_lanes, world.n_states, world.n_actions,
                       stochastic=bool(np.any(np.asarray(world.p) < 1.0)),
                       start=start, candidate_states=world.nonterminal_states)
    return m, q
