"""MBPO against model-free SAC on the pymunk robot (Janner et al. 2019).

The report's Dyna loop with MBPO's parts (``dyna_robot/mbpo``): after every real step a
batch of k-step branches is rolled out from real states through an ensemble of 7
probabilistic networks, and SAC takes G updates on batches that are 5 % real. Baselines:
the same SAC with the model switched off, at one update per real step, and at MBPO's G
updates per step (so that the update ratio alone is not mistaken for the model's gift).
The world: the report's Fig. 2 maze as the continuous robot, with distance shaping and a
little action noise. The robot evaluation protocol (``robot.evaluation_protocol.ROBOT_PROTOCOL``): each
training trial starts in a random free cell; every 500 real steps the policy's mean
action is evaluated from 20 fixed start cells spread over the maze, the same for every
agent and seed, and success = the share of them that reach G within 200 steps. A run is
scored by its real steps to a *sustained* 0.9 (the first evaluation after which success
stays >= 0.9 for two more; a run that never sustains it counts its budget, a lower
bound), the area under its success curve and its final success; over seeds by the median
and IQM with bootstrap 95 % intervals (``analysis.over_seeds.summary``, in each agent's
``series``). 5 seeds per agent, 10 for SAC at one update per step (cheap).

The collapse after success ("measure what changes when it happens"): per agent,
``series.<agent>.collapse`` sets the logged quantities (temperature, entropy, critic
loss, training success, model error) before and at each run's first fall from 0.9 to 0.5
or under (``analysis.collapse``), and ``collapsed_at_end`` replays every run that ends
fallen from its final checkpoint, with the mean and with sampled actions, and says where
its failed trials end (``analysis.failures``).

Claims tested (MBPO's and the background notes', not the report's):
1. the model saves real experience: MBPO sustains a success rate of 0.9 with at most a
   third of the real steps that SAC at one update per step needs;
2. not by the update ratio alone: MBPO also needs fewer real steps than SAC at G updates;
3. it saves samples, not compute: MBPO costs more CPU time to get there than SAC;
4. (ours) the learned model is what limits MBPO here: the same loop with the simulator
   itself as the world model (a perfect model, as the report's §3 comparisons) needs
   fewer real steps than MBPO with its ensemble.
"""

from __future__ import annotations

from dyna_robot.infra.experiment import Experiment, main
from dyna_robot.infra.mbpo_comparison import add_arguments, agents, compare, plot


def run(args) -> dict:
    return compare(args, "mbpo_robot", agents(args))


EXPERIMENT = Experiment(
    name="mbpo_robot", report_figure="— (MBPO)", group="robot",
    title="MBPO against model-free SAC on the pymunk robot, per real step and per CPU second",
    run=run, plot=plot, add_arguments=add_arguments, minutes=100, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
