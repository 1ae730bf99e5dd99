"""Agents as compositions of parts: a learner (Q-hat and its policy) and a world model.

Every agent runs in the one loop of ``dyna.run_dyna``; what differs is what is plugged in.
"""

from __future__ import annotations

import numpy as np

from .neural_model import NeuralWorldModel
from .table_model import PerfectModel, TableModel
from .tabular import TabularQ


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
        stochastic_model = world.p < 1.0
    return TableModel(n_lanes, world.n_states, world.n_actions, stochastic=stochastic_model,
                      start=start, candidate_states=world.nonterminal_states), learner


def neural_model_dyna_q(world, n_lanes: int, *, policy, gain, gamma: float,
                        rng: np.random.Generator, representation: int = 4, hidden=(5,),
                        eta: float = 0.05, momentum: float = 0.5, training: str = "once",
                        experience_path=None):
    """Lookup-table Q-hat with the neural-network world model of report §4.

    The network (``neural_model.NeuralWorldModel``) learns between trials from the
    experience file; run it with ``planning="after_trial"`` for the report's schedule.
    Returns ``(model, learner)`` for ``run_dyna`` / ``trials.run_trials``.
    """
    learner = TabularQ(n_lanes, world.n_states, world.n_actions, gamma=gamma, gain=gain,
                       policy=policy, rng=rng)
    model = NeuralWorldModel(world, n_lanes, rng, representation=representation, hidden=hidden,
                             eta=eta, momentum=momentum, training=training,
                             experience_path=experience_path)
    return model, learner
