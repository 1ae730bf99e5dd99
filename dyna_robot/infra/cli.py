"""The ``dyna-robot`` command: list, run one, regenerate the report's figures, compare
tables with networks, or write the results page from the JSONs."""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import os
import sys
from pathlib import Path

from . import results_page
from .arguments import folder
from ..store.checkpoint import trusting
from .experiment import (FIGURES_DIR, QUICK_DIR, _seed, parser_for, report_user_errors,
                         run_experiment, summary_line)
from .registry import all_experiments, experiment_paths, load_experiment
from .sweep import Run, add_sweep_arguments, run_sweep
from .user_errors import EXIT_USER_ERROR


def _list(_args) -> int:
    for e in all_experiments():
        pending = "  [full-scale run pending]" if e.full_run_pending else ""
        print(f"{e.name:32s} {e.report_figure:17s} {e.group:11s} ~{e.minutes:g} min  {e.title}{pending}")
    return 0


def _figure(args) -> int:
    try:
        experiment = load_experiment(args.name)
    except KeyError as err:  # no experiment of that name: a user's error, one line
        raise ValueError(err.args[0]) from None
    opts = parser_for(experiment).parse_args(args.options)
    record = run_experiment(experiment, opts)
    print(summary_line(experiment.name, record))
    return 0


def reproduce_one(config: dict, seed: int) -> dict:
    """One experiment script as a sweep run: ``config`` = {"name", "quick", "out"}."""
    experiment = load_experiment(config["name"])
    argv = (["--quick"] if config["quick"] else []) + ["--seed", str(seed)]
    argv += ["--out", config["out"]] if config["out"] else []
    record = run_experiment(experiment, parser_for(experiment).parse_args(argv))
    return {"verdict": record["verdict"], "wall_s": record.get("runtime", {}).get("wall_s")}


def _reproduce(args) -> int:
    """Every experiment of the chosen groups, each a (configuration, seed) run of the one
    sweep runner: in this process by default, over --jobs worker processes, or on a Dask
    cluster (--scheduler); --resume skips the experiments already finished."""
    chosen = [e for e in all_experiments() if args.all or e.group == "report"]
    out = str(Path(args.out).resolve()) if args.out is not None else None
    # --seed: the master seed every experiment runs with (a reviewer's held-out seed); the
    # committed figures are seed 0's
    runs = [Run(name=e.name, fn="dyna_robot.infra.cli:reproduce_one",
                config={"name": e.name, "quick": bool(args.quick), "out": out}, seed=args.seed)
            for e in chosen]
    folder = Path(out) if out else (QUICK_DIR if args.quick else FIGURES_DIR)
    options = {"resume": args.resume, "jobs": args.jobs}
    if args.scheduler is not None:
        options["scheduler"] = args.scheduler
    elif args.jobs == 1:  # in this process, one after another, threads left as they are
        options.update(executor=cf.ThreadPoolExecutor(max_workers=1), threads_per_run=None)
    # --trust-checkpoints: through the environment, which the sweep's workers inherit, so
    # that the runs' records (their configurations) are the same with it or without it
    with trusting(args.trust_checkpoints):
        result = run_sweep(runs, folder / "reproduce", **options)
    for run in runs:
        got = result.results.get(run.name)
        print(f"  {run.name:32s} {got['verdict'] if got else 'FAILED'}"
              + (f"  ({got['wall_s']:.1f} s)" if got and got.get("wall_s") else ""))
    print(f"done: {len(result.results)} of {len(runs)} experiments in {result.seconds:.1f} s"
          + (f"; failed: {', '.join(result.failed)}" if result.failed else ""))
    for path in results_page.write(folder):  # the results page, from the folder's JSONs
        print(f"wrote {path}")
    if result.failed and set(result.failed) <= set(result.user_errors):
        return EXIT_USER_ERROR  # each failure was a user's, said in one line above
    return result.exit_code


def _report(args) -> int:
    """Write the results page (``<folder>/README.md``) from the folder's JSON records, and,
    for figures/, the README's table of experiments; --check only says whether they are
    up to date (exit status 1 if not)."""
    folder = Path(args.folder).resolve() if args.folder else FIGURES_DIR
    if not folder.is_dir():
        raise FileNotFoundError(f"no folder {folder}")
    if args.check:
        stale = results_page.stale(folder)
        for path in stale:
            print(f"{path} is not what `dyna-robot report` writes from the JSONs")
        return 1 if stale else 0
    changed = results_page.write(folder)
    for path in changed:
        print(f"wrote {path}")
    if not changed:
        print(f"{folder / 'README.md'} is up to date")
    return 0


def _compare(args) -> int:
    """Run the table-against-network comparison and print its table."""
    experiment = load_experiment("table_vs_network")
    record = run_experiment(experiment, parser_for(experiment).parse_args(args.options))
    if record.get("quick"):
        print("\n" + summary_line(experiment.name, record))  # the run printed the table
        return 0
    print(f"\n{experiment.name}: {record['verdict']}")
    for c in record["claims"]:
        print(f"  - {c['verdict']}: {c['claim']}")
    return 0


def _play(args) -> int:
    """Score a saved robot run under the experiments' protocol (``robot.scoring``) and,
    with --gif, render its first evaluation trial."""
    from ..robot.policy import load
    from ..robot.scoring import episode_seeds, evaluate

    policy = load(args.run_dir, trust=args.trust_checkpoints or None)
    scored = evaluate(policy, episodes=args.episodes, seed=args.seed)
    n = scored["episodes"]
    where = "from the spread cells" if scored["cells"] else "from the task's own starts"
    success = ("no success measured (the task reports none)" if scored["success"] != scored["success"]
               else f"success {scored['success']:.2f} ({round(scored['success'] * n)} of {n} trials "
                    f"{where})")
    print(f"{args.run_dir}: {policy!r}, evaluation seed {scored['seed']}: {success}, mean return "
          f"{scored['return']:.2f}, mean steps {scored['steps']:.1f}")
    if args.gif:
        from .animation import record_episode

        state = {"carried": None, "start": True}

        def act(obs):
            action, state["carried"] = policy.predict(obs, state=state["carried"],
                                                      episode_start=[state["start"]])
            state["start"] = False
            return action

        env = policy.make_env(render_mode="rgb_array")
        options = {"cell": scored["cells"][0]} if scored["cells"] else None
        trial = record_episode(env, act, args.gif, seed=episode_seeds(scored["seed"], n)[0],
                               max_steps=policy.config.max_episode_steps, options=options,
                               fps=args.fps)
        env.close()
        start = f" from cell {tuple(options['cell'])}" if options else ""
        print(f"wrote {args.gif}: the first trial{start}, {trial['steps']} steps, return "
              f"{trial['return']:.2f}, {'reached G' if trial['is_success'] else 'G not reached'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="dyna-robot", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the experiments").set_defaults(func=_list)
    fig = sub.add_parser("figure", help="run one experiment by name (options after the name "
                         "go to the experiment, e.g. --quick --seed 3)",
                         epilog="experiments: " + ", ".join(experiment_paths())
                         + ". `dyna-robot figure NAME --help` lists NAME's own options; "
                           "`dyna-robot list` says what each is.")
    fig.add_argument("name")
    fig.add_argument("options", nargs=argparse.REMAINDER)
    fig.set_defaults(func=_figure)
    rep = sub.add_parser("reproduce", help="regenerate the report's figures into figures/")
    rep.add_argument("--quick", action="store_true", help="small settings, into figures/quick/")
    rep.add_argument("--all", action="store_true", help="also the long robot experiments")
    rep.add_argument("--out", type=folder, default=None, help="folder for the figures")
    rep.add_argument("--seed", type=_seed, default=0,
                     help="master seed of every experiment (default 0, the committed figures'); "
                          "another seed reruns the verdicts on held-out draws (use --out)")
    rep.add_argument("--trust-checkpoints", action="store_true",
                     help="also resume checkpoints pickled by an older version (reading a "
                          "pickle can run code: only for checkpoints you made yourself)")
    add_sweep_arguments(rep)
    # the experiments are independent runs: by default one worker per core
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    for action in rep._actions:
        if action.dest == "jobs":
            action.default, action.help = cores, (f"local worker processes, one experiment each "
                                                  f"at a time (default {cores}: this machine's cores)")
    rep.set_defaults(func=_reproduce)
    # no help of its own: `compare --help` goes to table_vs_network's parser, which lists
    # the options compare passes on
    cmp_ = sub.add_parser("compare", add_help=False,
                          help="lookup tables against networks: run the four compositions "
                          "and print the table (options go to the experiment, e.g. --quick "
                          "--runs 5; --help lists them)")
    cmp_.set_defaults(func=_compare)
    page = sub.add_parser("report", help="write figures/README.md (every claim, verdict and "
                          "number, from the JSONs) and the README's table of experiments")
    page.add_argument("--folder", default=None, help="the folder of JSON records (default figures/)")
    page.add_argument("--check", action="store_true",
                      help="write nothing; exit 1 if the page or the README's table is stale")
    page.set_defaults(func=_report)
    play = sub.add_parser("play", help="score a saved robot run (a folder with config.json and "
                          "checkpoint.pt) under the experiments' protocol; --gif renders a trial")
    play.add_argument("run_dir", help="the run's folder")
    play.add_argument("--episodes", type=int, default=20,
                      help="evaluation trials, from that many spread cells (default 20, the protocol's)")
    play.add_argument("--seed", type=int, default=None,
                      help="whose evaluation noise (default: the run's own seed, as its metrics)")
    play.add_argument("--gif", default=None, help="write the first trial as an animated GIF here")
    play.add_argument("--fps", type=int, default=10, help="frames per second of the GIF (default 10)")
    play.add_argument("--trust-checkpoints", action="store_true",
                      help="read a checkpoint pickled by an older version (it can run code)")
    play.set_defaults(func=_play)
    args, extra = parser.parse_known_args(argv)
    if args.command == "compare":  # everything after "compare" goes to the experiment
        args.options = extra
    elif extra:
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    return report_user_errors("dyna-robot", lambda: args.func(args))


if __name__ == "__main__":
    sys.exit(main())
