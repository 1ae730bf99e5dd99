"""MBPO against model-free SAC on the pymunk robot with the reward only at G: the variant
of ``mbpo_robot`` that leaves a model room.

With the smooth distance shaping of ``mbpo_robot`` every step pays in proportion to its
progress towards G, so the reward already says where to go and SAC (G = 1) sustains 0.9
by about 1700 real steps: little is left for planning to find. Here the shaping is off
(``shaping=False``): +1 on reaching G, the bump's -0.1 at a wall, nothing else, as the
report's grid world. The value of a state must then be learned by propagating the goal's
reward back through the maze, which is what the report's hypothetical experiences do.

Everything else is ``mbpo_robot``'s: the same agents, budgets, seeds (5, 10 for SAC at
G = 1), protocol (random training starts, 20 spread evaluation starts) and rules, minus
MBPO on the simulator (half of that experiment's CPU; its question, whether the learned
model limits MBPO, is asked there).

Claims tested (MBPO's, in this world): the model saves real experience (at most a third
of SAC's real steps at one update per step, to a sustained 0.9); not by the update ratio
alone; samples, not compute.
"""

from __future__ import annotations

from dyna_robot.infra.experiment import Experiment, main
from dyna_robot.infra.mbpo_comparison import add_arguments, agents, compare, plot

# DEVIATION (our variant, "the reward only at G"): no shaping; the bump's
# reward and everything else as mbpo_robot's world
WORLD = {"shaping": False}
WHERE = "With the reward only at G (no shaping): "


def run(args) -> dict:
    record = compare(args, "mbpo_robot_sparse", agents(args, world=WORLD, simulator=False))
    for claim in record["claims"]:
        claim["claim"] = WHERE + claim["claim"][0].lower() + claim["claim"][1:]
    return record


EXPERIMENT = Experiment(
    name="mbpo_robot_sparse", report_figure="— (MBPO)", group="robot",
    title="MBPO against model-free SAC on the robot with the reward only at G",
    run=run, plot=plot, add_arguments=add_arguments, minutes=90,
    doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
