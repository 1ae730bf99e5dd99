"""Report §5: Q-hat as a neural network, the world model a lookup table.

The report's network: one hidden layer of sigmoid units, a linear output, inputs (x_k,
a_k) binary-coded, eta = 0.05 with momentum, gamma = 0.9, trained by backpropagation
towards r + gamma max_b Q-hat(x_{k+1}, b); actions by the Boltzmann distribution; many
hypothetical steps per real step (``dyna_robot/report/neural_q.py``). Its final screen, after
161 trials and about 4 hours on a Sun workstation: a 17-step path, "the algorithm only
fails to improve since the DOWN action from the start state has not been learned yet."

The start cell: the screen draws the robot "O" at row 3, column 0 of the Fig. 2 maze, and
from there the optimum is 13 steps (leaving DOWN or RIGHT) and the route over the top
(leaving UP) exactly 17; from Fig. 2's S at (2, 0) no bump-free path has 17 steps. The §5
runs here start at (3, 0) (``report.neural_q.SECTION_5_START``).

Claims tested (report §5):
1. The outcome: "a shortest path of 17 steps has been achieved" within 161 trials.
1b. "the algorithm only fails to improve since the DOWN action from the start state has
   not been learned yet": DOWN is not the greedy action at S more often in the runs that
   end above the optimum than in those that reach it.
2. "when a reward is received, the weights are largely increased for the corresponding
   action and subsequent recalls from the net will reflect the reinforcement of that
   action, whatever the state is." Measured as how much more that action's value rises
   than the other actions' values, in the other states.
3. "after a random walk by states far from the goal, all actions are penalized, and the
   net 'unlearns' all that was previously learned."
4. "actions like LEFT and DOWN are rarely experienced and the network can't learn how
   good they are ... as fast as it learns RIGHT and UP actions."
5. "the other states in 'free-space' randomly changed their evaluation and most promising
   action along time and converged after a considerable amount of iterations": the churn
   of the greedy action in free space falls from the first third of the trials to the
   last, to below 5% a trial.
6. The final screen's numbers: the best action's probability 0.99 next to G and 0.32-0.58
   in free space, at the temperature the screen implies (the report gives none; at the
   package's 0.05 even Q* gives only about 0.77 below G).
Claims 2 and 3 are measured by probes on copies of the networks (one rewarded update,
on the untrained networks and on those after trials 1, 2, 4, ... and the last; 500
updates in states far from the goal); claim 4 by the updates each action received and
the error of Q-hat against Q* per action. Every verdict is decided on a 95% interval
over the runs.

DEVIATION (the report is silent): N = 20 hypothetical experiences per real step from
random visited states; temperature 0.05; reward 0 for bumps (the §3 world, whose lookup
table is the world model here); a trial is cut off after 4000 real steps.
"""

from __future__ import annotations

import time

import numpy as np

from dyna_robot.report.agents import table_model_neural_q
from dyna_robot.report.evaluation import greedy_path_lengths, optimal_q
from dyna_robot.stats import intervals
from dyna_robot.infra.arguments import positive_number
from dyna_robot.infra.experiment import UNTESTABLE, Experiment, Progress, claim, main
from dyna_robot.stats.paired import describe, independent_difference, paired_difference
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.infra.rules import Rule, Test, above, all_of, any_of, below, claim_by_rule, sized_arg
from dyna_robot.report.neural_q import (SECTION_5_GAMMA, SECTION_5_MAX_STEPS, SECTION_5_N_HYPOTHETICAL,
                                        SECTION_5_TEMPERATURE, section_5_world)
from dyna_robot.report.policies import Boltzmann
from dyna_robot.report.policy_map import best_actions, draw_policy_map, policy_map_text
from dyna_robot.report.run_by_trial import run_trials
from dyna_robot.worlds import DOWN, LEFT, RIGHT, UP
from dyna_robot.worlds.maze import cell_distances, shortest_path_length

GAMMA, TEMPERATURE, N_HYPOTHETICAL, MAX_STEPS = (SECTION_5_GAMMA, SECTION_5_TEMPERATURE,
                                                 SECTION_5_N_HYPOTHETICAL, SECTION_5_MAX_STEPS)
REPORT_TRIALS, REPORT_PATH = 161, 17
ACTIONS = ("UP", "DOWN", "RIGHT", "LEFT")


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None, help="runs (default 80; 2 with --quick)")
    parser.add_argument("--trials", type=int, default=None,
                        help=f"trials per run (default {REPORT_TRIALS}; 4 with --quick)")
    parser.add_argument("--inputs", choices=("binary", "integer"), default="binary",
                        help="input coding of (x, a): the report's final binary, or integers")
    parser.add_argument("--temperature", type=positive_number, default=TEMPERATURE,
                        help=f"the agent's Boltzmann temperature (default {TEMPERATURE}, the "
                             "package's; the report gives none, and its final screen implies "
                             "about 0.019)")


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


def unlearn_probe(learner, net, states, rng, n=500) -> tuple[float, float]:
    """Q-hat(below G, UP) before and after ``n`` real-like updates (reward 0, the true
    next state, random actions) in ``states``, on a copy of one lane's network."""
    world = learner.world
    s_pre = world.goal_state + world.maze.shape[1]  # the cell below G: UP enters G
    probe = learner.copy_of_lanes(None, net=_fresh_momentum(net))
    start = probe.values([0], [s_pre])[0, UP]
    for _ in range(n):
        s = rng.choice(states, size=1)
        a = rng.integers(0, world.n_actions, size=1)
        probe.update(np.array([0]), s, a, world.reward[s, a], world.next_state[s, a])
    end = probe.values([0], [s_pre])[0, UP]
    return float(start), float(end)


def relative_drop(start, end) -> np.ndarray:
    """(start - end) / |start|, 0 where start is 0."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    return np.where(start != 0, (start - end) / np.where(start != 0, np.abs(start), 1.0), 0.0)


def run(args) -> dict:
    # 80 runs (40 before: the unlearning share and the LEFT/DOWN error difference were
    # inconclusive on one of three master seeds)
    runs = sized_arg(args, "runs", quick=2, full=80, least=1)
    n_trials = sized_arg(args, "trials", quick=4, full=REPORT_TRIALS, least=2)
    world = section_5_world()  # the Fig. 2 maze from (3, 0); §3's rewards
    rng = np.random.default_rng(args.seed)
    policy = Boltzmann(args.temperature)
    model, learner = table_model_neural_q(world, runs, policy=policy, gamma=GAMMA, rng=rng,
                                          inputs=args.inputs)
    initial = learner.net.select(np.arange(runs))
    early = {}  # the networks right after trial 1 (the first reward), for the unlearning probe
    # the networks during and after training, for claim 2's probe: after trials 1, 2, 4, ...
    # and the last
    checkpoints = sorted({2 ** k for k in range(20) if 2 ** k < n_trials} | {n_trials})
    during = {}

    def measure(t):
        if t == 0:
            early["net"] = learner.net.select(np.arange(runs))
        if t + 1 in checkpoints:
            during[t + 1] = learner.net.select(np.arange(runs))
        greedy = learner.greedy_actions()
        return {"greedy": greedy_path_lengths(world, greedy), "greedy_actions": greedy,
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
    spread_trained = [[reward_probe(during[c].select([k]), codes, free, s_pre) for k in range(runs)]
                      for c in checkpoints]
    # the probes of claim 3: the networks right after the first reward, 500 reward-0
    # updates far from G against 500 anywhere (a control)
    dist = cell_distances(world.maze, world.maze.goal).ravel()
    far = free[dist[free] >= 8]
    # the probes' own stream: a child of the run's seed, independent of the run's draws
    # and of every other seed's (not seed + 1, which is the next seed's run)
    probe_rng = np.random.default_rng(np.random.SeedSequence(args.seed).spawn(1)[0])
    drops = [unlearn_probe(learner, early["net"].select([k]), far, probe_rng) for k in range(runs)]
    control = [unlearn_probe(learner, early["net"].select([k]), free, probe_rng) for k in range(runs)]
    far_states = free[dist[free] >= FAR]
    thirds = churn_by_third(m["greedy_actions"], far_states)
    claims = [the_outcome_is_a_17_step_path(world, shortest, m["greedy"], q, q_star),
              down_from_the_start_is_not_learned(world, shortest, q, q_star, args.seed),
              a_reward_raises_the_action_everywhere(spread_initial, spread_trained, checkpoints,
                                                    args.seed),
              a_walk_far_from_the_goal_unlearns(drops, control, args.seed),
              rare_actions_are_learned_slowly(learner.updates_per_action, q, q_star, free, args.seed),
              free_space_converges_eventually(thirds, args.seed),
              the_final_screen_probabilities(world, q, q_star, args.seed, args.temperature)]
    screen = (policy_map_text(world, q[0], policy) + f"\n\nShortest Path so far = "
              f"{shortest[0, -1]:.0f} steps\n\nReal Steps = {steps[0, -1]}\n\nTotal Trials = {n_trials}")
    print("\nrun 1, the report's final screen:\n" + screen)
    return {"series": {"steps": steps, "truncated": result["truncated"], "shortest_so_far": shortest,
                       "greedy_path": m["greedy"].T, "q_run_1": q[0], "final_screen_run_1": screen,
                       "updates_per_action": learner.updates_per_action,
                       "free_space_churn_by_third": thirds.T,
                       "reward_spread": {"untrained": spread_initial,
                                         **{f"after trial {c}": v for c, v in zip(checkpoints, spread_trained)}},
                       "unlearning_drop": {"far from G": relative_drop(*np.array(drops).T),
                                           "random states": relative_drop(*np.array(control).T)},
                       "unlearning_q_before_after": {"far from G": drops, "random states": control}},
            "claims": claims,
            "timing": {"wall_s_after_each_trial": m["wall"]},  # all runs together, this machine
            "config": {"runs": runs, "trials": n_trials, "gamma": GAMMA, "temperature": args.temperature,
                       "n_hypothetical": N_HYPOTHETICAL, "max_steps_per_trial": MAX_STEPS,
                       "hidden": learner.net.sizes[1], "eta": 0.05, "momentum": 0.5,
                       "inputs": args.inputs, "start": list(world.maze.start)}}


def plot(record, path):
    world = section_5_world()
    s = record["series"]
    fig, axes = subplots(1, 2, width=13.0, height=4.5)
    steps = np.asarray(s["steps"], dtype=float)
    shortest = np.asarray([[np.inf if v is None else v for v in row] for row in s["shortest_so_far"]])
    trials = np.arange(1, steps.shape[1] + 1)
    ax = axes[0, 0]
    lo, hi = np.percentile(steps, [25, 75], axis=0)
    band(ax, trials, np.median(steps, axis=0), lo, hi, "steps per trial", PALETTE[0])
    ax.plot(trials, np.median(shortest, axis=0), color=PALETTE[1], label="shortest trial so far (median)")
    optimum = shortest_path_length(world.maze)
    ax.axhline(optimum, color="0.3", ls=":", lw=1, label=f"optimum from {world.maze.start} ({optimum})")
    ax.axhline(REPORT_PATH, color=PALETTE[2], ls="--", lw=1, label=f"report: {REPORT_PATH} after {REPORT_TRIALS} trials")
    ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_title(f"§5: neural Q-hat, lookup-table model ({steps.shape[0]} runs; band 25-75%)")
    ax.legend(fontsize=7)
    lines = s["final_screen_run_1"].split("\n\n")[1:]
    draw_policy_map(axes[0, 1], world, np.asarray(s["q_run_1"], dtype=float),
                    Boltzmann(record["config"].get("temperature", TEMPERATURE)),
                    "run 1, the report's final screen: " + "; ".join(lines))
    axes[0, 1].title.set_fontsize(8)
    save(fig, path)


# -- the claims, each with its rule ---------------------------------------------------------
#
# Every verdict is decided on a 95% interval over the runs (``stats.intervals``):
# reproduced only where the interval clears the threshold, not reproduced where it lies
# wholly on the other side, inconclusive where it straddles it.

# report §5: "It is noticeable that a shortest path of 17 steps has been achieved" (the
# shortest path so far on its final screen, after 161 trials). The report ran once; a
# rule asking the greedy policy to reach G would fail its own screen, whose greedy
# actions from S lead into the obstacle. DEVIATION: we read its one run as typical of
# the agent: more than half of the runs make a trial of <= 17 steps within 161 trials.
REACHES_17 = Rule(
    reproduced=above("reached", 0.5, "more than {threshold:.0%} of the runs make a trial of "
                                     f"<= {REPORT_PATH} steps within the report's trials"),
    # a share's interval never excludes 0 once no run does; "some run does" is a count
    partly=Test("some run does", lambda m: m["reached"]["k"] > 0))


def the_outcome_is_a_17_step_path(world, shortest, greedy, q, q_star) -> dict:
    """1. The outcome after the report's 161 trials: a shortest path so far of 17 steps."""
    runs, n_trials = shortest.shape
    optimum = shortest_path_length(world.maze)
    reached = shortest <= REPORT_PATH
    first = np.where(reached.any(axis=1), reached.argmax(axis=1) + 1, n_trials + 1)
    median_first = float(np.median(first))
    when = ("the wall-clock seconds to it (this machine's) are in runtime.measured"
            if median_first <= n_trials else "never reached")
    greedy_ok = np.isfinite(greedy[-1])
    return claim_by_rule(
        f"Within {REPORT_TRIALS} trials a shortest path (so far) of {REPORT_PATH} steps is "
        f"achieved (from the §5 start {world.maze.start}, optimum {optimum}).",
        REACHES_17, {"reached": intervals.share(reached[:, -1])},
        f"shortest trial so far after {n_trials} trials: median {np.median(shortest[:, -1]):.0f} "
        f"steps ({int(reached[:, -1].sum())} of {runs} runs <= {REPORT_PATH}, "
        f"{int(np.sum(shortest[:, -1] <= optimum))} at the optimum {optimum}); first trial with a "
        f"path <= {REPORT_PATH}: median {median_first:.0f}, {when} (the report: {REPORT_TRIALS} "
        f"trials, about 4 hours); but the greedy policy after the last trial reaches G in only "
        f"{int(greedy_ok.sum())} of {runs} runs (median path {np.median(greedy[-1]):.0f}): the "
        f"Boltzmann choice escapes loops that the greedy one does not")


# report §5: "the algorithm only fails to improve since the DOWN action from the start
# state has not been learned yet". From (3, 0) DOWN and RIGHT both begin a 13-step path
# and UP the 17-step route over the top, so "not DOWN" alone is no failure (RIGHT is as
# good). What the sentence claims is a link: the runs that fail to improve are those that
# have not learned DOWN. DEVIATION: read as: DOWN is not the greedy action at S in a larger
# share of the runs that end above the optimum than of the runs that reach it (the
# difference of the two shares, independent groups of runs, bootstrap interval above 0).
DOWN_NOT_LEARNED = Rule(above("more", 0.0, "DOWN is not the greedy action at S in more of the "
                                           "runs that end above the optimum than of those at it "
                                           "(difference of shares above {threshold:g})"))


def down_from_the_start_is_not_learned(world, shortest, q, q_star, seed) -> dict:
    """1b. The runs that fail to improve have not learned DOWN from S."""
    optimum = shortest_path_length(world.maze)
    text = ("The algorithm fails to improve (above the optimum) because DOWN from the start "
            "state has not been learned yet.")
    s = world.start_state
    greedy_start = q[:, s].argmax(axis=1)
    above_optimum = shortest[:, -1] > optimum
    best = [ACTIONS[a] for a in np.flatnonzero(q_star[s] >= q_star[s].max() - 1e-12)]
    evidence = (f"{int(above_optimum.sum())} of {len(above_optimum)} runs end above the optimum "
                f"{optimum}; the greedy action at S in them: "
                + ", ".join(f"{ACTIONS[a]} {int(np.sum(greedy_start[above_optimum] == a))}"
                            for a in range(4))
                + f"; in the runs at the optimum: "
                + ", ".join(f"{ACTIONS[a]} {int(np.sum(greedy_start[~above_optimum] == a))}"
                            for a in range(4))
                + f" (optimal first moves from {world.maze.start}: {' and '.join(best)})")
    if above_optimum.sum() < 2 or (~above_optimum).sum() < 2:
        return claim(text, UNTESTABLE, evidence + "; fewer than 2 runs end above the optimum or "
                                                  "at it: no difference to measure")
    not_down = (greedy_start != DOWN).astype(float)
    more = independent_difference(not_down[above_optimum], not_down[~above_optimum], seed)
    measured = {"more": intervals.difference(more, unit="share not DOWN, above the optimum "
                                                        "minus at it")}
    return claim_by_rule(text, DOWN_NOT_LEARNED, measured,
                         evidence + f"; not DOWN: {100 * not_down[above_optimum].mean():.0f}% of the "
                         f"runs above the optimum, {100 * not_down[~above_optimum].mean():.0f}% of "
                         f"those at it, {describe(more)}")


# report §5: "when a reward is received, the weights are largely increased for the
# corresponding action and subsequent recalls from the net will reflect the reinforcement
# of that action, whatever the state is". The report describes the net while it learns:
# the untrained network shares the action's input bits across states, so there the rise
# is nearly automatic; the rule asks it of the networks during and after training (the
# probes after trials 1, 2, 4, ... and the last), and of the untrained one. DEVIATION:
# the report gives no share; "whatever the state is" read as: in more of the other states
# than chance (0.5 -- were the rises unrelated to the action, UP would rise more than the
# mean of the other actions in about half the states).
REWARD_SPREADS = Rule(
    reproduced=all_of(
        above("trained", 0.5, "during and after training (mean over the probes of a run, "
                              "mean over runs) the rewarded action rises more than the others "
                              "in more than {threshold:.0%} of the other states"),
        above("untrained", 0.5, "so it does for the untrained network")),
    partly=above("untrained", 0.5, "for the untrained network only (above {threshold:.0%})"))


def a_reward_raises_the_action_everywhere(spread_initial, spread_trained, checkpoints, seed) -> dict:
    """2. A reward raises the rewarded action's value in every state (and more than the
    other actions' values). ``spread_trained`` is (checkpoints, runs), None where the
    update hardly moves Q(below G, UP) (the reward is already expected there)."""
    text = "A reward raises the value of the rewarded action whatever the state is."
    untrained = np.array([np.nan if v is None else v for v in spread_initial], dtype=float)
    trained = np.array([[np.nan if v is None else v for v in row] for row in spread_trained], dtype=float)
    per_run = np.array([np.nanmean(col) if np.isfinite(col).any() else np.nan for col in trained.T])
    moved = np.isfinite(trained).sum(axis=0)
    evidence = (
        f"one update of Q(below G, UP) towards 1 (no momentum) on a copy of the network raises "
        f"Q(x, UP) more than the mean of the other actions at x in a mean "
        f"{100 * np.nanmean(untrained):.0f}% of the other states for the untrained network; for "
        f"the networks after trials " + ", ".join(str(c) for c in checkpoints) + " a mean "
        + ", ".join("-" if not np.isfinite(row).any() else f"{100 * np.nanmean(row):.0f}%"
                    for row in trained)
        + f" (the update hardly moves Q(below G, UP), the reward being already expected, in "
          f"{int(np.sum(~np.isfinite(trained)))} of {trained.size} probes; a run counts the "
          f"mean of its probes that move it, {int(np.sum(moved > 0))} of {len(moved)} runs have one)")
    ok_u, ok_t = untrained[np.isfinite(untrained)], per_run[np.isfinite(per_run)]
    if len(ok_u) < 2 or len(ok_t) < 2:
        return claim(text, UNTESTABLE, evidence + "; fewer than 2 runs with a probe: no interval")
    measured = {"trained": intervals.mean(ok_t, seed, unit="share of the other states"),
                "untrained": intervals.mean(ok_u, seed, unit="share of the other states")}
    return claim_by_rule(text, REWARD_SPREADS, measured, evidence, measure="trained")


# report §5: "after a random walk by states far from the goal, all actions are penalized,
# and the net 'unlearns' all that was previously learned". Two measures, robust to a run
# whose Q(below G, UP) is still near 0 after trial 1 (where a relative drop explodes):
# the far walk lowers Q(below G, UP) by more than a walk anywhere does (the control; the
# absolute drops, paired by run: the same networks), and it lowers it by at least 20% in
# most runs. DEVIATION: the report gives no size; "unlearns" read as a drop of at least
# 20% in more than half of the runs (Wilson); partly where only the first part holds.
BIG_DROP = 0.2
UNLEARNS = Rule(
    reproduced=all_of(
        above("drop", 0.5, f"the far walk lowers it by >= {BIG_DROP:.0%} in more than "
                           "{threshold:.0%} of the runs"),
        above("diff", 0.0, "by more than the control (paired difference of the drops above "
                           "{threshold:g})")),
    partly=above("diff", 0.0, "the far walk lowers it more than the control (paired difference "
                              "above {threshold:g})"))


def a_walk_far_from_the_goal_unlearns(far, anywhere, seed) -> dict:
    """3. Walks far from the goal make the net unlearn (against walks anywhere, a control).
    ``far`` and ``anywhere`` are per run (Q before, Q after) of Q(below G, UP)."""
    far, anywhere = np.asarray(far, float).reshape(-1, 2), np.asarray(anywhere, float).reshape(-1, 2)
    drops, control = relative_drop(*far.T), relative_drop(*anywhere.T)
    text = "After a walk through states far from the goal the net 'unlearns' what it had learned."
    evidence = (f"on the networks right after trial 1 (the first reward; Q(below G, UP) a median "
                f"{np.median(far[:, 0]):.3f} then), 500 updates with reward 0 in states >= 8 steps "
                f"from G lower it by a median {100 * np.median(drops):.0f}% (range "
                f"{100 * drops.min():.0f}% to {100 * drops.max():.0f}%; >= {BIG_DROP:.0%} in "
                f"{int(np.sum(drops >= BIG_DROP))} of {len(drops)} runs), 500 in random states by a "
                f"median {100 * np.median(control):.0f}%")
    if len(drops) < 2:
        return claim(text, UNTESTABLE, evidence + "; fewer than 2 runs: no interval")
    diff = paired_difference(far[:, 0] - far[:, 1], anywhere[:, 0] - anywhere[:, 1], seed)
    measured = {"drop": intervals.share(drops >= BIG_DROP),
                "diff": intervals.difference(diff, unit="drop of Q(below G, UP), far minus random states")}
    return claim_by_rule(text, UNLEARNS, measured,
                         evidence + f"; drop of Q, far minus random: {describe(diff)}", measure="drop")


# report §5: "actions like LEFT and DOWN are rarely experienced and the network can't learn
# how good they are for some states as fast as it learns RIGHT and UP actions". Two parts,
# each a paired difference over runs of LEFT and DOWN (their mean) against RIGHT and UP:
# fewer updates, and a larger |Q-hat - Q*| at the end; partly where one part holds.
RARE_ACTIONS = Rule(
    reproduced=all_of(
        below("rarer", 0.0, "LEFT and DOWN get a smaller share of the updates than RIGHT and UP "
                            "(paired difference below {threshold:g})"),
        above("slower", 0.0, "their error against Q* is larger (paired difference above "
                             "{threshold:g})")),
    partly=any_of(below("rarer", 0.0, "fewer updates"), above("slower", 0.0, "larger error"),
                  sentence="one of the two"))


def rare_actions_are_learned_slowly(updates_per_action, q, q_star, free, seed) -> dict:
    """4. Rarely tried actions (LEFT, DOWN) are learned slowly."""
    text = "LEFT and DOWN are rarely experienced and learned more slowly than RIGHT and UP."
    shares = updates_per_action / updates_per_action.sum(axis=1, keepdims=True)
    errors = np.abs(q[:, free] - q_star[free]).mean(axis=1)  # (runs, actions)
    share, error = np.median(shares, axis=0), np.median(errors, axis=0)
    evidence = ("share of updates per action (median, range over runs) " + ", ".join(
        f"{ACTIONS[a]} {100 * share[a]:.0f}% ({100 * shares[:, a].min():.0f}-{100 * shares[:, a].max():.0f})"
        for a in range(4))
        + "; mean |Q-hat - Q*| per action at the end (median, range) " + ", ".join(
            f"{ACTIONS[a]} {error[a]:.3f} ({errors[:, a].min():.3f}-{errors[:, a].max():.3f})"
            for a in range(4)))
    if len(shares) < 2:
        return claim(text, UNTESTABLE, evidence + "; fewer than 2 runs: no interval")
    rare, common = [LEFT, DOWN], [RIGHT, UP]
    rarer = paired_difference(shares[:, rare].mean(axis=1), shares[:, common].mean(axis=1), seed)
    slower = paired_difference(errors[:, rare].mean(axis=1), errors[:, common].mean(axis=1), seed)
    measured = {"slower": intervals.difference(slower, unit="|Q-hat - Q*|, LEFT/DOWN minus RIGHT/UP"),
                "rarer": intervals.difference(rarer, unit="share of updates, LEFT/DOWN minus RIGHT/UP")}
    return claim_by_rule(text, RARE_ACTIONS, measured,
                         evidence + f"; updates, LEFT/DOWN minus RIGHT/UP: {describe(rarer)}; error: "
                         f"{describe(slower)}", measure="slower")


# report §5: "the other states in 'free-space' randomly changed their evaluation and most
# promising action along time and converged after a considerable amount of iterations".
# The churn of a run: the share of free-space states (>= FAR steps from G) whose greedy
# action changes from one trial to the next. DEVIATION: "converged" read as: the churn
# falls from the first third of the trials to the last (paired over runs) and the last
# third's is below CONVERGED a trial (mean over runs); partly where it falls but not so far.
FAR, CONVERGED = 5, 0.05
FREE_SPACE_CONVERGES = Rule(
    reproduced=all_of(
        below("fall", 0.0, "the churn in free space falls from the first third of the trials "
                           "to the last (paired difference below {threshold:g})"),
        below("late", CONVERGED, "the last third's churn is below {threshold:.0%} a trial")),
    partly=below("fall", 0.0, "it falls (paired difference below {threshold:g}), not below "
                              f"{CONVERGED:.0%}"))


def churn_by_third(greedy_actions, states) -> np.ndarray:
    """Per run, the churn of the greedy action over ``states`` in each third of the trials:
    (3, runs). ``greedy_actions`` is (trials, runs, states)."""
    changed = np.diff(greedy_actions[:, :, states], axis=0) != 0  # (trials - 1, runs, states)
    return np.stack([part.mean(axis=(0, 2)) for part in np.array_split(changed, 3)])


def free_space_converges_eventually(thirds, seed) -> dict:
    """5. Free-space states keep changing their best action, then converge."""
    text = ("States in free space randomly change their most promising action along time and "
            "converge after a considerable number of iterations.")
    evidence = (f"churn of the greedy action over the states >= {FAR} steps from G, per third "
                f"of the trials (median over runs): "
                + ", ".join(f"{100 * np.median(t):.1f}%" for t in thirds))
    if thirds.shape[1] < 2:
        return claim(text, UNTESTABLE, evidence + "; fewer than 2 runs: no interval")
    fall = paired_difference(thirds[2], thirds[0], seed)
    measured = {"fall": intervals.difference(fall, unit="churn, last third minus first third"),
                "late": intervals.mean(thirds[2], seed, unit="churn a trial, last third")}
    return claim_by_rule(text, FREE_SPACE_CONVERGES, measured,
                         evidence + f"; last minus first third {describe(fall)}; the last third's "
                         f"mean churn {intervals.describe(measured['late'])}", measure="fall")


# report §5, the final screen: "the values of the probability of the best action for each
# state": 0.99 in the cell below G (where UP enters G) and 0.32-0.58 in the states off G's
# column. The probabilities depend on the Boltzmann temperature, which the report does not
# give: at the package's 0.05 even Q* gives the best action below G only about 0.77, so no
# Q-hat could show the screen's 0.99 there. The screen's own temperature is read off the
# screen instead: the one at which Q* (the converged values) gives 0.99 below G
# (``screen_temperature``, about 0.02). DEVIATION: at that temperature, read as: the mean
# over runs of the final Q-hat's probability below G above 0.9, and the mean over runs of
# its free-space median (>= FAR steps from G) inside the screen's 0.32-0.58; partly where
# one of the two holds.
SCREEN_NEXT_TO_G_VALUE, SCREEN_NEXT_TO_G, SCREEN_FREE_SPACE = 0.99, 0.9, (0.32, 0.58)
SCREEN_PROBABILITIES = Rule(
    reproduced=all_of(
        above("next_to_G", SCREEN_NEXT_TO_G, "at the screen's temperature the best action's "
                                              "probability below G is above {threshold:g}"),
        above("free_space", SCREEN_FREE_SPACE[0], "in free space above {threshold:g}"),
        below("free_space", SCREEN_FREE_SPACE[1], "below {threshold:g}")),
    partly=any_of(above("next_to_G", SCREEN_NEXT_TO_G, "below G"),
                  all_of(above("free_space", SCREEN_FREE_SPACE[0], "free space above"),
                         below("free_space", SCREEN_FREE_SPACE[1], "below")),
                  sentence="one of the two"))


def best_probability_below_g(world, q, temperature) -> np.ndarray:
    """The Boltzmann probability of the best action in the cell below G, per run of ``q``
    (runs, states, actions) or for one table (states, actions)."""
    s_pre = world.goal_state + world.maze.shape[1]
    return best_actions(np.asarray(q)[..., s_pre, :], Boltzmann(temperature))[1]


def screen_temperature(world, q_star, target: float = SCREEN_NEXT_TO_G_VALUE) -> float:
    """The temperature at which Q* gives the best action below G the probability
    ``target`` (bisection on log T: the probability falls as T rises)."""
    low, high = np.log(1e-4), np.log(1.0)
    for _ in range(60):
        mid = 0.5 * (low + high)
        if best_probability_below_g(world, q_star, np.exp(mid)) > target:
            low = mid
        else:
            high = mid
    return float(np.exp(0.5 * (low + high)))


def screen_probabilities(world, q, temperature) -> tuple[np.ndarray, np.ndarray]:
    """Per run: the best action's probability below G, and its median over the free-space
    states (>= FAR steps from G), at ``temperature``."""
    _, probability, _ = best_actions(q, Boltzmann(temperature))  # (runs, states)
    free = world.nonterminal_states
    dist = cell_distances(world.maze, world.maze.goal).ravel()
    far = free[dist[free] >= FAR]
    return best_probability_below_g(world, q, temperature), np.median(probability[:, far], axis=1)


def the_final_screen_probabilities(world, q, q_star, seed, temperature=TEMPERATURE) -> dict:
    """6. The screen's numbers: ~0.99 next to G, 0.32-0.58 in free space, at the temperature
    the screen implies."""
    text = ("After convergence the best action's probability is about 0.99 next to G and "
            "0.32-0.58 in free space (the final screen), at the temperature the screen implies.")
    t_screen = screen_temperature(world, q_star)
    next_to_g, free_space = screen_probabilities(world, q, t_screen)
    ours_next, ours_free = screen_probabilities(world, q, temperature)
    star_next, star_free = screen_probabilities(world, q_star[None], t_screen)
    evidence = (f"the screen's temperature (Q* gives 0.99 below G): {t_screen:.4f}; there Q* gives "
                f"{star_free[0]:.2f} as the free-space median (states >= {FAR} steps from G); the "
                f"final Q-hat's probability of its best action below G: median "
                f"{np.median(next_to_g):.2f} (range {next_to_g.min():.2f}-{next_to_g.max():.2f}), "
                f"free-space median: median over runs {np.median(free_space):.2f} (range "
                f"{free_space.min():.2f}-{free_space.max():.2f}); at the agent's temperature "
                f"{temperature:g} Q* gives "
                f"{best_probability_below_g(world, q_star, temperature):.2f} below G and Q-hat "
                f"{np.median(ours_next):.2f} below G, {np.median(ours_free):.2f} in free space")
    if len(next_to_g) < 2:
        return claim(text, UNTESTABLE, evidence + "; fewer than 2 runs: no interval")
    measured = {"next_to_G": intervals.mean(next_to_g, seed, unit="probability of the best action"),
                "free_space": intervals.mean(free_space, seed, unit="probability of the best action")}
    return claim_by_rule(text, SCREEN_PROBABILITIES, measured, evidence, measure="free_space")


EXPERIMENT = Experiment(
    name="sec_5_neural_q", report_figure="§5 (final screen)",
    title="Q-hat as a neural network with a lookup-table world model", run=run, plot=plot,
    add_arguments=add_arguments, minutes=2.5, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
