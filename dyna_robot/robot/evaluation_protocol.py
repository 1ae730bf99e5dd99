"""The robot evaluation protocol's settings: how a robot run starts and is evaluated, how
many seeds an agent runs, and the success threshold a run must sustain. How the runs are
scored over seeds is ``analysis.over_seeds``."""

from __future__ import annotations

# -- the robot evaluation protocol, the one place it is set --------------------------------
# "The robot experiments train with random starts and evaluate on a fixed set of >= 20
# start positions spread over the free cells, the same for every agent and seed"
# (the protocol's words): every agent config of mbpo_robot, mbpo_rollout_length,
# model_error_compounding, mpc_robot and mpc_horizon takes these settings.
ROBOT_PROTOCOL = dict(start="random", eval_starts="spread", eval_episodes=20)
# --quick takes the same path with a few evaluation trials (a check that it runs, not a result)
QUICK_PROTOCOL = dict(start="random", eval_starts="spread", eval_episodes=3)
# "with >= 5 seeds per agent (more for SAC, which is cheap)": SAC at one update
# per step runs SAC_SEED_FACTOR times as many (its first SEEDS are the other agents' seeds)
SEEDS = 5
SAC_SEED_FACTOR = 2
THRESHOLD = 0.9  # "real steps to a *sustained* 0.9"
HOLD = 2  # "the first evaluation after which it stays >= 0.9 for two more"


def protocol_settings(quick: bool) -> dict:
    """The protocol's settings of a robot run config: ``ROBOT_PROTOCOL``, or
    ``QUICK_PROTOCOL`` with --quick."""
    return dict(QUICK_PROTOCOL if quick else ROBOT_PROTOCOL)
