"""CEM-MPC's planning horizons, with and without a value bootstrap: the settings of
``experiments/mpc_horizon.py``'s runs, which ``experiments/mpc_value_error.py`` measures
again from their checkpoints.
"""

from __future__ import annotations

from ..mpc import MPCConfig
from ..mpc.run import QUICK
from ..robot.evaluation_protocol import protocol_settings
from .rules import sized

HORIZONS = (1, 5, 10, 20, 50)
# (its evaluation trials are the protocol's 20; they were 5 before the protocol)
MPC = dict(planner="cem", model_hidden=64, model_layers=3)


def horizon_configs(args) -> tuple[dict, dict]:
    """The run settings shared by every setting, and each setting's ``MPCConfig`` by its
    label ("k = 5", "k = 5, V"): what the runs are (``mpc_horizon`` runs them,
    ``mpc_value_error`` measures them)."""
    base = {**MPC, **sized(args, quick=dict(QUICK, total_steps=150), full={}),
            **protocol_settings(args.quick), "device": args.device}
    horizons = sized(args, quick=(1, 5), full=HORIZONS)
    base["total_steps"] = args.steps if args.steps is not None else (base.get("total_steps") or 2000)
    configs = {f"k = {k}{', V' if v else ''}": MPCConfig(**{**base, "horizon": k, "value_bootstrap": v})
               for k in horizons for v in (False, True)}
    return base, configs
