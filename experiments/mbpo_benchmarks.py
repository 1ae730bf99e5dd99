"""MBPO and SAC on tasks with known answers, beside Stable-Baselines3's SAC.

Before "MBPO needs more real steps than SAC on the robot" can be a finding, the package's
SAC and MBPO must do what they are known to do where the answer is known. Two Gymnasium
tasks: ``Pendulum-v1`` (200-step episodes, returns from about -1600 to about -150; solved
above -200) and MuJoCo's ``InvertedPendulum-v5`` (up to 1000 steps, +1 per step while
the pole stays up; solved at 1000). Agents, through the public ``train`` with ``env_id``:

* the package's SAC, one gradient update per real step (G = 1), and G = 10;
* MBPO with the MBPO authors' InvertedPendulum configuration: 7 members, 5 elites,
  4 x 200 units, real ratio 0.05, k = 1, G = 10, 500 random steps first, the model
  trained every 250 steps, epochs of 250 steps (the model buffer holds the last epoch's
  branches), SAC's entropy target -0.05;
* Stable-Baselines3's SAC (G = 1) at the same SAC settings: the external reference.

SAC's settings for every SAC here (ours and SB3's): 2 x 256 units, Adam 3e-4, batch 256,
tau 0.005, gamma 0.99, the entropy coefficient learned from 1.0, target entropy -|A|:
SAC's published defaults, which SB3 uses too.

Claims tested (Janner et al. 2019, and the check of our SAC):
1. (ours) The package's SAC learns as SB3's does: real steps to the threshold within
   1.5x of SB3's (median over seeds), on every task.
2. MBPO reaches the threshold in at least 3x fewer real steps than SAC (G = 1), on every
   task ("MBPO ... matches the asymptotic performance of the best model-free algorithms
   ... with a fraction of the samples").
Real steps to the threshold: the first evaluation (mean return of the evaluation trials,
deterministic actions) at or above it; a run that never gets there counts its whole
budget (a lower bound, said so).
"""

from __future__ import annotations

import numpy as np
import torch

from dyna_robot.infra.benchmark_tasks import EVAL_EPISODES, TASKS, steps_to_threshold
from dyna_robot.infra.experiment import Experiment, main
from dyna_robot.infra.plotting import PALETTE, band, save, subplots
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized
from dyna_robot.infra.sweep import add_sweep_arguments
from dyna_robot.mbpo import MBPOConfig
from dyna_robot.mbpo.run import QUICK, load_run
from dyna_robot.mbpo.sb3_reference import SB3SACConfig
from dyna_robot.robot.driver import read_metrics
from dyna_robot.analysis.over_seeds import ratio_interval
from dyna_robot.analysis.curves import columns, curve, rows_of, timing_of
from dyna_robot.infra.robot_runs import RUNS_DIR, run_agents, run_dir_of, seeds_of
from dyna_robot.seeding import integer_seeds, spawn_streams

QUICK_TASKS = ("Pendulum-v1",)
SAC = dict(sac_hidden=256, sac_layers=2, sac_lr=3e-4, sac_batch_size=256, tau=0.005,
           gamma=0.99, init_alpha=1.0, init_steps=500)
# the MBPO authors' InvertedPendulum configuration (mbpo/examples/config/inverted_pendulum.py):
# epochs of 250 steps, so the model buffer keeps the branches of the last 250 real steps
# (100 000, one model's), and the temperature's entropy target -0.05, not -|A|
MBPO_PAPER = dict(ensemble_size=7, n_elites=5, model_hidden=200, model_layers=4, real_ratio=0.05,
                  rollout_min_length=1, rollout_max_length=1, updates_per_step=10,
                  model_train_freq=250, epoch_length=250, model_retain_epochs=1,
                  target_entropy=-0.05)
ENTROPY_ABLATION = "MBPO, SAC's entropy target"
AGENTS = ("SAC, G = 1", "SAC, G = 10", "MBPO", "SB3 SAC, G = 1", "MBPO, simulator as model",
          ENTROPY_ABLATION)
# The ablation "the simulator as a perfect model on Pendulum (is the learner
# the limit or the model?)": MBPO's loop with the task's own simulator answering every
# branch (``robot.simulators``). DEVIATION (compute): on Pendulum only, on the first 3
# seeds, each run stopped once 3 evaluations in a row reach the threshold.
ABLATION_TASKS, ABLATION_SEEDS = ("Pendulum-v1",), 3
ABLATION_AGENTS = ("MBPO, simulator as model", ENTROPY_ABLATION)
# A confound of the Pendulum comparison: MBPO runs the authors' InvertedPendulum entropy
# target (-0.05) while SAC keeps its default -|A| = -1. This ablation is MBPO with SAC's
# target, on the simulator ablation's seeds and stop rule, so that the model's gain is not
# mistaken for (or hidden by) a temperature choice.


def add_arguments(parser):
    parser.add_argument("--seeds", type=int, default=None, help="seeds per agent and task (default 5; 1 with --quick)")
    parser.add_argument("--tasks", nargs="+", default=None, choices=list(TASKS),
                        help="tasks to run (default: both)")
    parser.add_argument("--agents", nargs="+", default=None, choices=AGENTS,
                        help="run only these agents (default: all four); the claims need all "
                             "but SAC (G = 10), and each agent's finished runs are kept with --resume")
    parser.add_argument("--device", default="cpu", help="torch device: cpu or cuda")
    add_sweep_arguments(parser)


def agents_for(task: str, args) -> dict:
    spec = {k: v for k, v in TASKS[task].items() if k != "threshold"}
    base = dict(env_id=task, eval_episodes=EVAL_EPISODES, device=args.device, **SAC, **spec)
    if args.quick:
        base.update({k: v for k, v in QUICK.items() if k not in ("eval_episodes", "updates_per_step")},
                    total_steps=300, max_episode_steps=spec["max_episode_steps"], eval_every=100)
    extra = {"experiment": "mbpo_benchmarks", "task": task}
    paper = {} if args.quick else MBPO_PAPER
    every = {"SAC, G = 1": MBPOConfig(**base, use_model=False, updates_per_step=1, extra=extra),
             "SAC, G = 10": MBPOConfig(**base, use_model=False, updates_per_step=10, extra=extra),
             "MBPO": MBPOConfig(**{**base, **paper}, extra=extra),
             "SB3 SAC, G = 1": SB3SACConfig(**base, updates_per_step=1, extra=extra)}
    if task in ABLATION_TASKS:
        every["MBPO, simulator as model"] = MBPOConfig(
            **{**base, **paper}, world_model="simulator", stop_return=TASKS[task]["threshold"],
            extra=extra)
        every[ENTROPY_ABLATION] = MBPOConfig(
            **{**base, **paper, "target_entropy": None}, stop_return=TASKS[task]["threshold"],
            extra=extra)
    chosen = getattr(args, "agents", None) or AGENTS
    return {label: config for label, config in every.items() if label in chosen}


# MBPO's Pendulum runs of commit 51381d7, made with the ensemble's old fit rule: each fit
# measured its epochs against the weights it started from and kept those when no epoch
# beat them by 1 % (``robot.ensemble``; the MBPO reference measures a fit's epochs
# against each other). Kept, with their config.json, as the ablation of that rule.
BEFORE_FIX = RUNS_DIR / "mbpo_benchmarks" / "before_fix"


def model_fit_ablation(task: str, fixed_rows, threshold: float, patience: int) -> dict | None:
    """MBPO with the old fit rule (the runs in ``BEFORE_FIX``) beside the fixed rule, per
    seed: real steps to the threshold, the model's final held-out error, and the share of
    evaluations whose latest fit kept its starting weights (``patience`` epochs, none
    better: only the old rule can do that; the fixed rule trains at least patience + 1)."""
    old_runs = sorted((BEFORE_FIX / task).glob("mbpo-seed*/metrics.csv"))
    if not old_runs:
        return None

    def describe(rows_per_seed):
        steps, reached = steps_to_threshold(rows_per_seed, threshold)
        fitted = [[r for r in rows if r["model_fits"] > 0] for rows in rows_per_seed]
        return {"steps_to_threshold": steps.tolist(), "reached": reached.tolist(),
                "median_steps": float(np.median(steps)),
                "final_holdout_mse": [float(rows[-1]["model_holdout_mse"]) for rows in rows_per_seed],
                "fits_kept_starting_weights": [float(np.mean([r["model_epochs"] == patience for r in f]))
                                               for f in fitted]}

    return {"what": ("MBPO's ensemble fit rule: 'before' measures each fit's epochs against the "
                     "weights it starts from (commit 51381d7, runs in figures/runs/mbpo_benchmarks/"
                     "before_fix), 'after' against each other (the MBPO reference). The 'before' "
                     "runs also had epochs of 1000 steps (a model buffer of 400 000 branches) and "
                     "SAC's entropy target -1, not the authors' 250 and -0.05, so their steps to "
                     "the threshold mix the two changes; the model's own numbers (held-out error, "
                     "fits that kept their starting weights) are the fit rule's alone"),
            "before": describe([read_metrics(p) for p in old_runs]), "after": describe(fixed_rows)}


def on_ablation_seeds(reach, ablation: str, ablation_seeds, seeds, beside) -> dict:
    """Real steps to the threshold of an ablation agent (run on ``ablation_seeds`` only)
    and of the agents ``beside`` it on the same seeds."""
    on = [seeds.index(s) for s in ablation_seeds]
    out = {"seeds": list(ablation_seeds)}
    for label in (ablation, *beside):
        if label in reach:
            steps, hit = reach[label]
            steps, hit = (steps, hit) if label == ablation else (steps[on], hit[on])
            out[label] = {"steps_to_threshold": steps.tolist(), "reached": hit.tolist(),
                          "median": float(np.median(steps))}
    return out


def simulator_ablation(reach, simulator_seeds, seeds) -> dict:
    """Real steps to the threshold on the ablation's seeds: MBPO's loop with the task's own
    simulator as its model, beside the learned model's MBPO and the SACs on the same seeds.
    If the perfect model is no faster than the learned one, the learner and the recipe (k,
    G, real ratio) are the limit, not the model."""
    beside = [label for label in reach if label not in ABLATION_AGENTS]
    return {"what": " ".join(simulator_ablation.__doc__.split()),
            **on_ablation_seeds(reach, "MBPO, simulator as model", simulator_seeds, seeds, beside)}


def entropy_ablation(reach, ablation_seeds, seeds) -> dict:
    """Real steps to the threshold of MBPO with SAC's entropy target (-|A|) beside MBPO with
    the authors' (-0.05) and SAC (G = 1) on the same seeds: whether the temperature, not the
    model, decides MBPO's ratio on this task."""
    return {"what": " ".join(entropy_ablation.__doc__.split()),
            **on_ablation_seeds(reach, ENTROPY_ABLATION, ablation_seeds, seeds, ("MBPO", "SAC, G = 1"))}


MODEL_CHECK_EPISODES, MODEL_CHECK_K = 3, 10


@torch.no_grad()
def model_errors(config: MBPOConfig, run_dir, seed: int) -> dict | None:
    """How right a finished MBPO run's ensemble is where its policy goes: the run's
    learner and model from its checkpoint; ``MODEL_CHECK_EPISODES`` real episodes with the
    policy's mean action in a fresh copy of the task (seeds from a stream of their own);
    then the elites' mean prediction of every transition. Each error is a root mean
    square, divided by that of a baseline that knows nothing: the state after 1 and after
    ``MODEL_CHECK_K`` open-loop steps (the model fed its own predictions and the real
    actions) against "nothing moves" (the start state copied), the reward against the
    episodes' mean reward. Below 1: the model knows something; near 0: it knows the task.
    None where the run left no checkpoint (a copy of the committed run folders)."""
    try:
        learner, model = load_run(run_dir, config, seed)
    except FileNotFoundError:
        return None
    env = config.make_env()
    obs_all, act_all, rew_all = [], [], []
    for episode_seed in integer_seeds(spawn_streams(seed, ("model_check",))["model_check"],
                                      MODEL_CHECK_EPISODES):
        obs, _ = env.reset(seed=episode_seed)
        observations, actions, rewards, ended, t = [obs], [], [], False, 0
        while not ended and t < config.max_episode_steps:
            a = learner.mean_action(obs[None])[0]
            obs, r, terminated, truncated, _ = env.step(a)
            observations.append(obs), actions.append(a), rewards.append(r)
            ended, t = terminated or truncated, t + 1
        obs_all.append(np.array(observations, dtype=np.float32))
        act_all.append(np.array(actions, dtype=np.float32))
        rew_all.append(np.array(rewards, dtype=np.float32))
    env.close()
    ens, k = model.ensemble, MODEL_CHECK_K
    one_state, one_copy, reward_err, reward_all, k_state, k_copy = [], [], [], [], [], []
    for obs, act, rew in zip(obs_all, act_all, rew_all):
        o, a = torch.as_tensor(obs[:-1]), torch.as_tensor(act)
        next_mean, reward_mean = ens.mean_step(o, a)  # (elites, n, obs), (elites, n)
        one_state.append(((next_mean.mean(0).numpy() - obs[1:]) ** 2).sum(1))
        one_copy.append(((obs[:-1] - obs[1:]) ** 2).sum(1))
        reward_err.append((reward_mean.mean(0).numpy() - rew) ** 2)
        reward_all.append(rew)
        starts = np.arange(0, len(act) - k + 1, k)  # open loop over disjoint windows
        if len(starts):
            state = torch.as_tensor(obs[starts]).expand(ens.n_elites, -1, -1).clone()
            for j in range(k):
                action = torch.as_tensor(act[starts + j]).expand(ens.n_elites, -1, -1)
                state, _ = ens.mean_step(state, action)
            k_state.append(((state.mean(0).numpy() - obs[starts + k]) ** 2).sum(1))
            k_copy.append(((obs[starts] - obs[starts + k]) ** 2).sum(1))
    rms = lambda parts: float(np.sqrt(np.mean(np.concatenate(parts))))  # noqa: E731
    rewards = np.concatenate(reward_all)
    reward_spread = float(np.sqrt(np.mean((rewards - rewards.mean()) ** 2)))
    return {"episodes": MODEL_CHECK_EPISODES, "transitions": int(len(rewards)),
            "one_step_state": rms(one_state) / max(rms(one_copy), 1e-12),
            "reward": rms(reward_err) / max(reward_spread, 1e-12),
            "reward_rmse": rms(reward_err), "reward_std": reward_spread,
            f"open_loop_{k}_state": (rms(k_state) / max(rms(k_copy), 1e-12)) if k_state else None,
            "policy_return": float(np.mean([r.sum() for r in rew_all]))}


def run(args) -> dict:
    seeds = seeds_of(args, full=5)
    tasks = args.tasks or sized(args, quick=QUICK_TASKS, full=tuple(TASKS))
    series, reach, timing, ablations = {}, {}, {}, {}
    for task in tasks:
        configs = agents_for(task, args)
        seeds_per_agent = {label: seeds[:ABLATION_SEEDS] if label in ABLATION_AGENTS else seeds
                           for label in configs}
        rows = run_agents(f"mbpo_benchmarks/{task}", configs, seeds_per_agent, args, args.quick)
        threshold = TASKS[task]["threshold"]
        reach[task] = {label: steps_to_threshold(v, threshold) for label, v in rows.items()}
        series[task] = {label: {"seeds": seeds_per_agent[label],
                                "runs": columns(v, ("step", "updates", "eval_return"))}
                        for label, v in rows.items()}
        timing[task] = timing_of(rows)
        if "MBPO" in rows:
            checks = [model_errors(configs["MBPO"], run_dir_of(args, f"mbpo_benchmarks/{task}", "MBPO", s), s)
                      for s in seeds]
            ablations.setdefault(task, {})["model_errors"] = {
                "what": " ".join(model_errors.__doc__.split("\n\n")[0].split()), "per_seed": checks}
        if ENTROPY_ABLATION in rows:
            ablations.setdefault(task, {})["entropy_target"] = entropy_ablation(
                reach[task], seeds_per_agent[ENTROPY_ABLATION], seeds)
        if "MBPO, simulator as model" in rows:
            ablations.setdefault(task, {})["simulator_as_model"] = simulator_ablation(
                reach[task], seeds_per_agent["MBPO, simulator as model"], seeds)
        if "MBPO" in rows and not args.quick:
            fit_rule = model_fit_ablation(task, rows["MBPO"], threshold, MBPOConfig().model_patience)
            if fit_rule is not None:
                ablations.setdefault(task, {})["model_fit_rule"] = fit_rule
    claims = [our_sac_learns_as_sb3s(reach), mbpo_needs_fewer_real_steps(reach)]
    return {"series": series, "claims": claims, "timing": timing, "ablations": ablations,
            "config": {"tasks": {t: TASKS[t] for t in tasks}, "seeds": seeds, "sac": SAC,
                       "mbpo_paper": MBPO_PAPER, "eval_episodes": EVAL_EPISODES,
                       "agents": {t: {k: c.to_dict() for k, c in agents_for(t, args).items()} for t in tasks}}}


def plot(record, path):
    tasks = list(record["series"])
    fig, axes = subplots(1, len(tasks), width=5.5 * len(tasks), height=4.0)
    for ax, task in zip(axes[0], tasks):
        for color, (label, s) in zip(PALETTE, record["series"][task].items()):
            runs, total = [rows_of(r) for r in s["runs"]], record["config"]["tasks"][task]["total_steps"]
            # the budget's end on the grid too, so a run stopped once solved is drawn to there
            grid = np.unique(np.concatenate([[r["step"] for r in rows] for rows in runs] + [[total]]))
            grid, values = curve(runs, "eval_return", grid=grid, hold_to=total)
            band(ax, grid, np.nanmedian(values, axis=0), np.nanmin(values, axis=0),
                 np.nanmax(values, axis=0), f"{label} ({len(s['runs'])} seeds)", color)
        ax.axhline(record["config"]["tasks"][task]["threshold"], color="0.3", ls=":", lw=1)
        ax.set_xlabel("real environment steps")
        ax.set_ylabel("evaluation return")
        ax.set_title(task, fontsize=9)
        # Pendulum's returns rise from below; InvertedPendulum's curves hug 100 and 1000
        if task.startswith("Pendulum"):
            ax.legend(fontsize=7, loc="lower right")
        else:
            ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(0.42, 0.5))
    fig.suptitle("MBPO and SAC against SB3's SAC (median, band: min-max over seeds)", fontsize=10)
    save(fig, path)


def _interval(a, b) -> str:
    """The ratio of medians' 95% bootstrap interval (each agent's runs resampled on their
    own), for the evidence: the seed-to-seed spread of the claim's ratio."""
    if len(a) < 2 or len(b) < 2:
        return "no interval (one run)"
    low, high = ratio_interval(a, b, seed=0)["ci"]
    return f"95% interval {low:.2f} to {high:.2f}"


def _describe(steps, reached) -> str:
    return (f"median {np.median(steps):.0f} real steps ({int(reached.sum())}/{len(reached)} "
            f"seeds got there{'' if reached.all() else '; the others count their whole budget'})")


SAC_MATCHES_SB3 = Rule(
    reproduced=Test("on every task our SAC's median steps to the threshold are within "
                    "{ratio}x of SB3's, both reaching it in most seeds",
                    lambda m, ratio: all(t["ours_ok"] and t["sb3_ok"] and 1 / ratio <= t["ratio"] <= ratio
                                         for t in m.values()), ratio=1.5),
    partly=Test("on some task", lambda m, ratio: any(t["ours_ok"] and t["sb3_ok"]
                                                    and 1 / ratio <= t["ratio"] <= ratio
                                                    for t in m.values()), ratio=1.5))


def _missing(reach, labels) -> str | None:
    """The agents a claim compares that were not run (``--agents``)."""
    gone = sorted({label for r in reach.values() for label in labels if label not in r})
    return ", ".join(gone) or None


def not_run(text, missing) -> dict:
    from dyna_robot.infra.experiment import UNTESTABLE, claim
    return claim(text, UNTESTABLE, f"not run here ({missing}; see --agents)")


def our_sac_learns_as_sb3s(reach) -> dict:
    text = ("(ours) The package's SAC learns as Stable-Baselines3's SAC does at the same "
            "settings.")
    if missing := _missing(reach, ("SAC, G = 1", "SB3 SAC, G = 1")):
        return not_run(text, missing)
    measured, parts = {}, []
    for task, r in reach.items():
        (ours, ours_hit), (sb3, sb3_hit) = r["SAC, G = 1"], r["SB3 SAC, G = 1"]
        ratio = float(np.median(ours) / max(np.median(sb3), 1))
        measured[task] = {"ratio": ratio, "ours_ok": ours_hit.mean() > 0.5, "sb3_ok": sb3_hit.mean() > 0.5}
        parts.append(f"{task}: ours {_describe(ours, ours_hit)}, SB3 {_describe(sb3, sb3_hit)}, "
                     f"ratio {ratio:.2f} ({_interval(ours, sb3)})")
    return claim_by_rule(text, SAC_MATCHES_SB3, measured, "; ".join(parts))


# DEVIATION (our rule; the paper gives no test): the point ratio of medians decides the
# size of the gain, its bootstrap interval (below 1) that there is a gain beyond seed noise
MBPO_IS_FASTER = Rule(
    reproduced=Test("on every task MBPO's median steps to the threshold are <= 1/{factor} of "
                    "SAC's (G = 1), the ratio's 95% interval below 1, MBPO reaching it in most seeds",
                    lambda m, factor: all(t["mbpo_ok"] and t["ratio"] <= 1 / factor and t["below_1"]
                                          for t in m.values()), factor=3),
    partly=Test("on some task", lambda m, factor: any(
        t["mbpo_ok"] and t["ratio"] <= 1 / factor and t["below_1"] for t in m.values()), factor=3))


def mbpo_needs_fewer_real_steps(reach) -> dict:
    text = ("MBPO reaches the threshold return in at least 3x fewer real steps than SAC "
            "(Janner et al. 2019).")
    if missing := _missing(reach, ("MBPO", "SAC, G = 1")):
        return not_run(text, missing)
    measured, parts = {}, []
    for task, r in reach.items():
        (mbpo, mbpo_hit), (sac, sac_hit) = r["MBPO"], r["SAC, G = 1"]
        ratio = float(np.median(mbpo) / max(np.median(sac), 1))
        below_1 = len(mbpo) > 1 and len(sac) > 1 and ratio_interval(mbpo, sac, seed=0)["ci"][1] < 1
        measured[task] = {"ratio": ratio, "mbpo_ok": mbpo_hit.mean() > 0.5, "below_1": below_1}
        g10 = f", SAC (G = 10) {_describe(*r['SAC, G = 10'])}" if "SAC, G = 10" in r else ""
        parts.append(f"{task}: MBPO {_describe(mbpo, mbpo_hit)}, SAC (G = 1) {_describe(sac, sac_hit)}"
                     f"{g10}; MBPO / SAC {ratio:.2f} ({_interval(mbpo, sac)})")
    return claim_by_rule(text, MBPO_IS_FASTER, measured, "; ".join(parts))


EXPERIMENT = Experiment(
    name="mbpo_benchmarks", report_figure="— (MBPO check)", group="robot",
    title="MBPO and SAC on Pendulum and InvertedPendulum, beside Stable-Baselines3's SAC",
    run=run, plot=plot, add_arguments=add_arguments, minutes=120,
    doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
