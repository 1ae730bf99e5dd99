"""Report §5: Q-hat as a neural network, the world model a lookup table.

The report's network: one hidden layer of sigmoid units, a linear output, inputs (x_k,
a_k) binary-coded, eta = 0.05 with momentum, gamma = 0.9, trained by backpropagation
towards r + gamma max_b Q-hat(x_{k+1}, b); actions by the Boltzmann distribution; many
hypothetical steps per real step (``dyna_robot/report/neural_q.py``). Its final screen, after
161 trials and about 4 hours on a Sun workstation: a 17-step path (the optimum is 14),
"the algorithm only fails to improve since the DOWN action from the start state has not
been learned yet."

Claims tested (report §5):
1. The outcome: a 17-step path within 161 trials, DOWN from the start not learned (in
   this package's maze DOWN and RIGHT tie as first moves, so the test is of a
   near-optimal, not optimal, result).
2. "when a reward is received, the weights are largely increased for the corresponding
   action and subsequent recalls from the net will reflect the reinforcement of that
   action, whatever the state is." Measured as how much more that action's value rises
   than the other actions' values, in the other states.
3. "after a random walk by states far from the goal, all actions are penalized, and the
   net 'unlearns' all that was previously learned."
4. "actions like LEFT and DOWN are rarely experienced and the network can't learn how
   good they are ... as fast as it learns RIGHT and UP actions."
Claims 2 and 3 are measured by probes on copies of the networks (one rewarded update;
500 updates in states far from the goal); claim 4 by the updates each action received
and the error of Q-hat against Q* per action.

DEVIATION (the report is silent): N = 20 hypothetical experiences per real step from
random visited states; temperature 0.05; reward 0 for bumps (the §3 world, whose lookup
table is the world model here); a trial is cut off after 4000 real steps.
"""

from __future__ import annotations

import time

import numpy as np

from dyna_robot.report.agents import table_model_neural_q
from dyna_robot.report.evaluation import greedy_path_lengths, optimal_q
from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
from dyna_robot.report.neural_q import (SECTION_5_GAMMA, SECTION_5_MAX_STEPS, SECTION_5_N_HYPOTHETICAL,
                                        SECTION_5_TEMPERATURE)
from dyna_robot.report.policies import Boltzmann
from dyna_robot.report.policy_map import draw_policy_map, policy_map_text
from dyna_robot.report.run_by_trial import run_trials
from dyna_robot.worlds import DOWN, LEFT, UP, GridWorld
from dyna_robot.worlds.maze import cell_distances

GAMMA, TEMPERATURE, N_HYPOTHETICAL, MAX_STEPS = (SECTION_5_GAMMA, SECTION_5_TEMPERATURE,
                                                 SECTION_5_N_HYPOTHETICAL, SECTION_5_MAX_STEPS)
REPORT_TRIALS, REPORT_PATH = 161, 17
POLICY = Boltzmann(TEMPERATURE)
ACTIONS = ("UP", "DOWN", "RIGHT", "LEFT")


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="runs (default 10; 2 with --quick)")
    parser.add_argument("--trials", type=int, default=None,
                        help=f"trials per run (default {REPORT_TRIALS}; 4 with --quick)")
    parser.add_argument("--inputs", choices=("binary", "integer"), default="binary",
                        help="input coding of (x, a): the report's final binary, or integers")


def _fresh_momentum(net):
    """A probe copy starts with no momentum, so its change is this update's alone."""
    for steps in (net.weight_steps, net.bias_steps):
        for a in steps:
            a[...] = 0.0
    return net


def reward_probe(net, codes, free, s_pre):
    """One update of Q(s_pre, UP) towards r = 1 on a copy of a network: the share of the
    other free states where Q(x, UP) rises more than the mean rise of the other actions
    there (the reward reinforcing UP "whatever the state is"), or None when the update
    hardly moves Q(s_pre, UP) (an already trained network)."""
    net = _fresh_momentum(net)
    flat = codes.reshape(1, -1, codes.shape[2])
    before = net(flat)[0, :, 0].reshape(codes.shape[:2])
    net.train_pattern(codes[s_pre, UP][None], np.array([[1.0]]))
    rise = net(flat)[0, :, 0].reshape(codes.shape[:2]) - before
    if rise[s_pre, UP] <= 1e-3:
        return None
    others = free[free != s_pre]
    rest = np.delete(rise, UP, axis=1).mean(axis=1)
    return float(np.mean(rise[others, UP] > rest[others]))


def unlearn_probe(learner, net, states, rng, n=500) -> float:
    """Relative drop of Q-hat(below G, UP) after ``n`` real-like updates (reward 0, the
    true next state, random actions) in ``states``, on a copy of one lane's network."""
    world = learner.world
    s_pre = world.goal_state + world.maze.shape[1]  # the cell below G: UP enters G
    probe = learner.copy_of_lanes(None, net=_fresh_momentum(net))
    start = probe.values([0], [s_pre])[0, UP]
    for _ in range(n):
        s = rng.choice(states, size=1)
        a = rng.integers(0, world.n_actions, size=1)
        probe.update(np.array([0]), s, a, world.reward[s, a], world.next_state[s, a])
    end = probe.values([0], [s_pre])[0, UP]
    return float((start - end) / abs(start)) if start != 0 else 0.0


# -- the claims, each with its rule ---------------------------------------------------------

NEAR_OPTIMAL = Rule(
    # the report's final screen: "a shortest path of 17 steps has been achieved" (the
    # shortest path so far); its greedy actions from S lead into the obstacle, so a rule
    # that asked the greedy policy to reach G would fail the report's own result
    reproduced=Test("more than {share:.0%} of the runs find a path <= {path} steps within "
                    "the report's trials", lambda m, share, path: m["share_reached"] > share,
                    share=0.5, path=REPORT_PATH),
    partly=Test("some run does", lambda m: m["share_reached"] > 0))


def the_outcome_is_a_near_optimal_path(world, shortest, greedy, q, q_star) -> dict:
    """1. The outcome after the report's 161 trials: a near-optimal path, not an optimal one."""
    runs, n_trials = shortest.shape
    reached = shortest <= REPORT_PATH
    first = np.where(reached.any(axis=1), reached.argmax(axis=1) + 1, n_trials + 1)
    median_first = float(np.median(first))
    when = ("the wall-clock seconds to it (this machine's) are in runtime.measured"
            if median_first <= n_trials else "never reached")
    best_at_start = np.flatnonzero(q_star[world.start_state] >= q_star[world.start_state].max() - 1e-12)
    greedy_start = q[:, world.start_state].argmax(axis=1)
    greedy_ok = np.isfinite(greedy[-1])
    return claim_by_rule(
        f"Within {REPORT_TRIALS} trials a shortest path (so far) of {REPORT_PATH} steps is "
        "achieved (optimum 14); the algorithm fails to improve because DOWN from S is not "
        "learned yet.",
        NEAR_OPTIMAL, {"share_reached": reached[:, -1].mean()},
        f"shortest trial so far after {n_trials} trials: median {np.median(shortest[:, -1]):.0f} "
        f"steps ({100 * reached[:, -1].mean():.0f}% of runs <= {REPORT_PATH}); first trial with a "
        f"path <= {REPORT_PATH}: median {median_first:.0f}, {when} (the report: {REPORT_TRIALS} "
        f"trials, about 4 hours); but the greedy policy after the last trial reaches G in only "
        f"{int(greedy_ok.sum())} of {runs} runs (median path {np.median(greedy[-1]):.0f}): the "
        f"Boltzmann choice escapes loops that the greedy one does not. Greedy action at S: "
        + ", ".join(f"{ACTIONS[a]} {100 * np.mean(greedy_start == a):.0f}%" for a in range(4))
        + "; in this maze the optimal first moves are "
        + " and ".join(ACTIONS[a] for a in best_at_start)
        + " (they tie), so 'DOWN not learned' is no failure here")


REWARD_SPREADS = Rule(
    reproduced=Test(">= {share:.0%} for the untrained network",
                    lambda m, share: m["untrained"] >= share, share=0.5),
    partly=Test(">= {share:.0%}", lambda m, share: m["untrained"] >= share, share=0.25))


def a_reward_raises_the_action_everywhere(spread_initial, spread_final) -> dict:
    """2. A reward raises the rewarded action's value in every state (and more than the
    other actions' values)."""
    runs = len(spread_final)
    spread_final_ok = [v for v in spread_final if v is not None]
    med_initial = float(np.median([v for v in spread_initial if v is not None]))
    return claim_by_rule(
        "A reward raises the value of the rewarded action whatever the state is.",
        REWARD_SPREADS, {"untrained": med_initial},
        f"one update of Q(below G, UP) towards 1 (no momentum) raises Q(x, UP) more than the "
        f"mean of the other actions at x in a median {100 * med_initial:.0f}% of the other states "
        f"for the untrained network; for the trained networks the update hardly moves "
        f"Q(below G, UP) in {runs - len(spread_final_ok)} of {runs} runs"
        + (f" and the share is a median {100 * np.median(spread_final_ok):.0f}% in the others"
           if spread_final_ok else ""))


UNLEARNS = Rule(
    reproduced=Test("the far walk lowers it by >= {big:.0%} and more than the control",
                    lambda m, big: m["drop"] >= big and m["drop"] > m["control"], big=0.2),
    partly=Test("by more than the control and {floor:.0%}",
                lambda m, floor: m["drop"] > max(m["control"], floor), floor=0.05))


def a_walk_far_from_the_goal_unlearns(drops, control) -> dict:
    """3. Walks far from the goal make the net unlearn (against walks anywhere, a control)."""
    drop, ctrl = float(np.median(drops)), float(np.median(control))
    return claim_by_rule(
        "After a walk through states far from the goal the net 'unlearns' what it had learned.",
        UNLEARNS, {"drop": drop, "control": ctrl},
        f"on the networks right after trial 1 (the first reward), 500 updates with reward 0 in "
        f"states >= 8 steps from G lower Q(below G, UP) by a median {100 * drop:.0f}% (range "
        f"{100 * min(drops):.0f}% to {100 * max(drops):.0f}%), 500 in random states by "
        f"{100 * ctrl:.0f}%")


def _left_and_down_fewest(m) -> bool:
    return set(np.argsort(m["share"])[:2]) == {LEFT, DOWN}


def _left_and_down_worst(m) -> bool:
    return set(np.argsort(m["error"])[-2:]) == {LEFT, DOWN}


RARE_ACTIONS = Rule(
    reproduced=Test("LEFT and DOWN get the fewest updates and have the largest errors",
                    lambda m: _left_and_down_fewest(m) and _left_and_down_worst(m)),
    partly=Test("one of the two", lambda m: _left_and_down_fewest(m) or _left_and_down_worst(m)))


def rare_actions_are_learned_slowly(updates_per_action, q, q_star, free) -> dict:
    """4. Rarely tried actions (LEFT, DOWN) are learned slowly."""
    shares = updates_per_action / updates_per_action.sum(axis=1, keepdims=True)
    share = np.median(shares, axis=0)
    errors = np.abs(q[:, free] - q_star[free]).mean(axis=1)  # (runs, actions)
    error = np.median(errors, axis=0)
    return claim_by_rule(
        "LEFT and DOWN are rarely experienced and learned more slowly than RIGHT and UP.",
        RARE_ACTIONS, {"share": share, "error": error},
        "share of updates per action (median, range over runs) " + ", ".join(
            f"{ACTIONS[a]} {100 * share[a]:.0f}% ({100 * shares[:, a].min():.0f}-{100 * shares[:, a].max():.0f})"
            for a in range(4))
        + "; mean |Q-hat - Q*| per action at the end (median, range) " + ", ".join(
            f"{ACTIONS[a]} {error[a]:.3f} ({errors[:, a].min():.3f}-{errors[:, a].max():.3f})"
            for a in range(4)))


def run(args) -> dict:
    runs = args.runs if args.runs is not None else sized(args, quick=2, full=10)
    n_trials = args.trials if args.trials is not None else sized(args, quick=4, full=REPORT_TRIALS)
    if runs < 1 or n_trials < 2:
        raise ValueError("--runs must be >= 1 and --trials >= 2")
    world = GridWorld(p=1.0)  # §3: reward 1 at G, 0 otherwise
    rng = np.random.default_rng(args.seed)
    model, learner = table_model_neural_q(world, runs, policy=POLICY, gamma=GAMMA, rng=rng,
                                          inputs=args.inputs)
    initial = learner.net.select(np.arange(runs))
    early = {}  # the networks right after trial 1 (the first reward), for the unlearning probe

    def measure(t):
        if t == 0:
            early["net"] = learner.net.select(np.arange(runs))
        return {"greedy": greedy_path_lengths(world, learner.greedy_actions()),
                "wall": np.array(time.perf_counter() - t0)}

    t0 = time.perf_counter()
    result = run_trials(world, model, learner, n_trials=n_trials, n_hypothetical=N_HYPOTHETICAL,
                        rng=rng, max_steps_per_trial=MAX_STEPS, measure=measure,
                        progress=Progress("sec_5 neural Q"))
    steps, m = result["steps"], result["measures"]
    shortest = np.minimum.accumulate(np.where(result["truncated"], np.inf, steps), axis=1)
    q, q_star = learner.q, optimal_q(world, GAMMA)
    free = world.nonterminal_states
    s_pre = world.goal_state + world.maze.shape[1]
    # the probes of claim 2: one rewarded update on copies of the untrained and the
    # trained networks
    codes = learner.input_codes
    spread_initial = [reward_probe(initial.select([k]), codes, free, s_pre) for k in range(runs)]
    spread_final = [reward_probe(learner.net.select([k]), codes, free, s_pre) for k in range(runs)]
    # the probes of claim 3: the networks right after the first reward, 500 reward-0
    # updates far from G against 500 anywhere (a control)
    dist = cell_distances(world.maze, world.maze.goal).ravel()
    far = free[dist[free] >= 8]
    # the probes' own stream: a child of the run's seed, independent of the run's draws
    # and of every other seed's (not seed + 1, which is the next seed's run)
    probe_rng = np.random.default_rng(np.random.SeedSequence(args.seed).spawn(1)[0])
    drops = [unlearn_probe(learner, early["net"].select([k]), far, probe_rng) for k in range(runs)]
    control = [unlearn_probe(learner, early["net"].select([k]), free, probe_rng) for k in range(runs)]
    claims = [the_outcome_is_a_near_optimal_path(world, shortest, m["greedy"], q, q_star),
              a_reward_raises_the_action_everywhere(spread_initial, spread_final),
              a_walk_far_from_the_goal_unlearns(drops, control),
              rare_actions_are_learned_slowly(learner.updates_per_action, q, q_star, free)]
    screen = (policy_map_text(world, q[0], POLICY) + f"\n\nShortest Path so far = "
              f"{shortest[0, -1]:.0f} steps\n\nReal Steps = {steps[0, -1]}\n\nTotal Trials = {n_trials}")
    print("\nrun 1, the report's final screen:\n" + screen)
    return {"series": {"steps": steps, "truncated": result["truncated"], "shortest_so_far": shortest,
                       "greedy_path": m["greedy"].T, "q_run_1": q[0], "final_screen_run_1": screen,
                       "updates_per_action": learner.updates_per_action,
                       "reward_spread": {"untrained": spread_initial, "trained": spread_final},
                       "unlearning_drop": {"far from G": drops, "random states": control}},
            "claims": claims,
            "timing": {"wall_s_after_each_trial": m["wall"]},  # all runs together, this machine
            "config": {"runs": runs, "trials": n_trials, "gamma": GAMMA, "temperature": TEMPERATURE,
                       "n_hypothetical": N_HYPOTHETICAL, "max_steps_per_trial": MAX_STEPS,
                       "hidden": learner.net.sizes[1], "eta": 0.05, "momentum": 0.5,
                       "inputs": args.inputs}}


def plot(record, path):
    world = GridWorld(p=1.0)
    s = record["series"]
    fig, axes = subplots(1, 2, width=13.0, height=4.5)
    steps = np.asarray(s["steps"], dtype=float)
    shortest = np.asarray([[np.inf if v is None else v for v in row] for row in s["shortest_so_far"]])
    trials = np.arange(1, steps.shape[1] + 1)
    ax = axes[0, 0]
    lo, hi = np.percentile(steps, [25, 75], axis=0)
    band(ax, trials, np.median(steps, axis=0), lo, hi, "steps per trial", PALETTE[0])
    ax.plot(trials, np.median(shortest, axis=0), color=PALETTE[1], label="shortest trial so far (median)")
    ax.axhline(14, color="0.3", ls=":", lw=1, label="optimum (14)")
    ax.axhline(REPORT_PATH, color=PALETTE[2], ls="--", lw=1, label=f"report: {REPORT_PATH} after {REPORT_TRIALS} trials")
    ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_title(f"§5: neural Q-hat, lookup-table model ({steps.shape[0]} runs; band 25-75%)")
    ax.legend(fontsize=7)
    lines = s["final_screen_run_1"].split("\n\n")[1:]
    draw_policy_map(axes[0, 1], world, np.asarray(s["q_run_1"], dtype=float), POLICY,
                    "run 1, the report's final screen: " + "; ".join(lines))
    axes[0, 1].title.set_fontsize(8)
    save(fig, path)


EXPERIMENT = Experiment(
    name="sec_5_neural_q", report_figure="§5 (final screen)",
    title="Q-hat as a neural network with a lookup-table world model", run=run, plot=plot,
    add_arguments=add_arguments, minutes=2.5, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
