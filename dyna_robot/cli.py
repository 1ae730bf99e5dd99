"""The ``dyna-robot`` command: list, run one, or regenerate the report's figures."""

from __future__ import annotations

import argparse
import sys
import time

from .experiment import parser_for, run_experiment
from .registry import all_experiments, load_experiment


def _list(_args) -> int:
    for e in all_experiments():
        print(f"{e.name:32s} {e.report_figure:17s} {e.group:7s} ~{e.minutes:g} min  {e.title}")
    return 0


def _figure(args) -> int:
    experiment = load_experiment(args.name)
    opts = parser_for(experiment).parse_args(args.options)
    record = run_experiment(experiment, opts)
    print(f"{experiment.name}: {record['verdict']} -- {record['evidence']}")
    return 0


def _reproduce(args) -> int:
    chosen = [e for e in all_experiments() if args.all or e.group == "report"]
    t0 = time.perf_counter()
    for i, experiment in enumerate(chosen, 1):
        print(f"[{i}/{len(chosen)}] {experiment.name} ({experiment.report_figure}) ...", flush=True)
        argv = (["--quick"] if args.quick else []) + (["--out", str(args.out)] if args.out else [])
        record = run_experiment(experiment, parser_for(experiment).parse_args(argv))
        print(f"      {record['verdict']}  ({record.get('runtime', {}).get('wall_s', 0):.1f} s)",
              flush=True)
    print(f"done: {len(chosen)} experiments in {time.perf_counter() - t0:.1f} s")
    return 0


def _compare(args) -> int:
    """Run the table-against-network comparison and print its table."""
    experiment = load_experiment("table_vs_network")
    record = run_experiment(experiment, parser_for(experiment).parse_args(args.options))
    print(f"\n{experiment.name}: {record['verdict']}")  # the run printed the table
    for c in record["claims"]:
        print(f"  - {c['verdict']}: {c['claim']}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="dyna-robot", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the experiments").set_defaults(func=_list)
    fig = sub.add_parser("figure", help="run one experiment by name (options after the name "
                         "go to the experiment, e.g. --quick --seed 3)")
    fig.add_argument("name")
    fig.add_argument("options", nargs=argparse.REMAINDER)
    fig.set_defaults(func=_figure)
    rep = sub.add_parser("reproduce", help="regenerate the report's figures into figures/")
    rep.add_argument("--quick", action="store_true", help="small settings, into figures/quick/")
    rep.add_argument("--all", action="store_true", help="also the long robot experiments")
    rep.add_argument("--out", default=None, help="folder for the figures")
    rep.set_defaults(func=_reproduce)
    cmp_ = sub.add_parser("compare", help="lookup tables against networks: run the four "
                          "compositions and print the table (options go to the experiment, "
                          "e.g. --quick --runs 5)")
    cmp_.set_defaults(func=_compare)
    args, extra = parser.parse_known_args(argv)
    if args.command == "compare":  # everything after "compare" goes to the experiment
        args.options = extra
    elif extra:
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        return args.func(args)
    except (KeyError, FileNotFoundError, ValueError) as err:
        print(f"dyna-robot: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
