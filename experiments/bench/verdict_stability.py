"""Benchmark: do the report's verdicts hold on held-out master seeds?

A reviewer reruns a replication with a seed of their own. This script does it for them:
it runs every experiment of the "report" group (``dyna-robot reproduce``) at full scale
with two other master seeds (default 1 and 2), reads the committed figures (master seed 0)
beside them, and prints, claim by claim, the three verdicts.

A claim is *stable* when its verdict is the same on all three seeds. The goal: at least
95% of the claims stable, and every claim that is not stable ``inconclusive`` on at least
one seed (a verdict that flips between two decisive words is decided on noise: its rule
needs its interval). The table and the summary go to ``figures/verdict_stability.json``.

Usage::

    python experiments/bench/verdict_stability.py              # seeds 1 and 2, --jobs 2
    python experiments/bench/verdict_stability.py --seeds 3 4 --jobs 1
    python experiments/bench/verdict_stability.py --keep runs/  # keep the held-out figures
    python experiments/bench/verdict_stability.py --keep runs/ --tabulate  # table them again

It costs two runs of ``dyna-robot reproduce`` (see ``bench_reproduce.py``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dyna_robot import __version__
from dyna_robot.infra import cli
from dyna_robot.infra.experiment import FIGURES_DIR, INCONCLUSIVE
from dyna_robot.infra.registry import all_experiments

GOAL = 0.95  # the share of claims whose verdict is the same on every seed


def report_names() -> list[str]:
    return [e.name for e in all_experiments() if e.group == "report"]


def read_records(folder: Path, names: list[str]) -> dict[str, dict]:
    """Each experiment's JSON record in ``folder`` (a missing one is left out)."""
    out = {}
    for name in names:
        path = folder / f"{name}.json"
        if path.exists():
            out[name] = json.loads(path.read_text())
    return out


def stability_table(records: dict[int, dict[str, dict]]) -> dict:
    """Claim by claim, the verdict under each master seed, from ``records[seed][name]``.

    Claims are matched by their place in the experiment's list (their text is the report's
    words, the same under every seed; a differing text is said in the row)."""
    seeds = sorted(records)
    names = [n for n in records[seeds[0]] if all(n in records[s] for s in seeds)]
    rows = []
    for name in names:
        lists = [records[s][name]["claims"] for s in seeds]
        for i in range(max(len(c) for c in lists)):
            claims = [c[i] if i < len(c) else None for c in lists]
            verdicts = [c["verdict"] if c else "missing" for c in claims]
            texts = {c["claim"] for c in claims if c}
            stable = len(set(verdicts)) == 1
            rows.append({"experiment": name, "index": i, "claim": claims[0]["claim"] if claims[0] else "",
                         # a claim about the report (no role: not ours, not a sanity check)
                         "about_report": bool(claims[0]) and claims[0].get("role") is None,
                         "verdicts": dict(zip(map(str, seeds), verdicts)), "stable": stable,
                         # an unstable claim is excused only where one seed says inconclusive
                         "excused": stable or INCONCLUSIVE in verdicts,
                         **({"texts_differ": True} if len(texts) > 1 else {})})
    n = len(rows)
    stable = sum(r["stable"] for r in rows)
    report_rows = [r for r in rows if r["about_report"]]
    overall = {name: {str(s): records[s][name]["verdict"] for s in seeds} for name in names}
    # "rows", not "claims": this is a benchmark's table, not an experiment's record
    return {"seeds": seeds, "rows": rows, "n_claims": n, "n_stable": stable,
            "stable_share": stable / n if n else None,
            "n_report_claims": len(report_rows), "n_report_stable": sum(r["stable"] for r in report_rows),
            "unexcused": [f"{r['experiment']}[{r['index']}]" for r in rows if not r["excused"]],
            "goal": GOAL, "met": bool(n) and stable / n >= GOAL and all(r["excused"] for r in rows),
            "overall_verdicts": overall}


def print_table(table: dict, stream=sys.stdout) -> None:
    seeds = table["seeds"]
    head = "| experiment | claim | " + " | ".join(f"seed {s}" for s in seeds) + " | stable |"
    print(head, file=stream)
    print("|" + "---|" * (len(seeds) + 3), file=stream)
    for r in table["rows"]:
        mark = "yes" if r["stable"] else ("no (inconclusive on one)" if r["excused"] else "**no**")
        print(f"| {r['experiment']} | {r['index'] + 1}. {r['claim'][:60]} | "
              + " | ".join(r["verdicts"][str(s)] for s in seeds) + f" | {mark} |", file=stream)
    print(f"\n{table['n_stable']} of {table['n_claims']} claims stable "
          f"({100 * (table['stable_share'] or 0):.1f}%; goal >= {100 * GOAL:.0f}%; of the "
          f"{table['n_report_claims']} about the report, {table['n_report_stable']}); "
          f"unstable and never inconclusive: {', '.join(table['unexcused']) or 'none'}; "
          f"goal {'met' if table['met'] else 'MISSED'}", file=stream)


def rerun_some(names: list[str], seed: int, folder: Path, jobs: int) -> int:
    """``dyna-robot figure NAME --seed SEED --out FOLDER`` for each name, ``jobs`` at a
    time, each in a process of its own; the first failure's exit code, else 0."""
    folder.mkdir(parents=True, exist_ok=True)
    waiting, running, code = list(names), [], 0
    while waiting or running:
        while waiting and len(running) < max(1, jobs):
            name = waiting.pop(0)
            print(f"master seed {seed}: dyna-robot figure {name} --seed {seed} --out {folder}",
                  flush=True)
            running.append((name, subprocess.Popen(
                [sys.executable, "-m", "dyna_robot.infra.cli", "figure", name, "--seed", str(seed),
                 "--out", str(folder)], stdout=subprocess.DEVNULL)))
        time.sleep(1.0)
        for name, proc in list(running):
            if proc.poll() is not None:
                running.remove((name, proc))
                if proc.returncode != 0:
                    print(f"{name} --seed {seed} failed (exit {proc.returncode})", file=sys.stderr)
                    code = code or proc.returncode
    return code


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2],
                        help="held-out master seeds (default 1 2); seed 0 is read from figures/")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--keep", type=Path, default=None,
                        help="keep each seed's figures in KEEP/seed_S/ (default: a temporary folder)")
    parser.add_argument("--reference", type=Path, default=FIGURES_DIR,
                        help="folder of the master seed 0 records (default figures/)")
    parser.add_argument("--only", nargs="+", default=None, metavar="NAME",
                        help="rerun only these report experiments into KEEP/seed_S/ (each by "
                             "`dyna-robot figure NAME --seed S`), keeping the other records "
                             "there: after a change to those experiments alone")
    parser.add_argument("--tabulate", action="store_true",
                        help="run nothing: tabulate the records already in KEEP/seed_S/ "
                             "(a finished run's --keep folder)")
    args = parser.parse_args(argv)
    if args.tabulate and args.keep is None:
        parser.error("--tabulate reads the records of --keep: name the folder")
    if args.only and args.keep is None:
        parser.error("--only reruns some records inside --keep's folders: name the folder")
    unknown = sorted(set(args.only or ()) - set(report_names()))
    if unknown:
        parser.error(f"--only: not report experiments: {', '.join(unknown)}")
    if 0 in args.seeds:
        parser.error("seed 0 is the committed figures' (read from --reference); name others")
    names = report_names()
    records = {0: read_records(args.reference, names)}
    missing = sorted(set(names) - set(records[0]))
    if missing:
        parser.error(f"{args.reference} has no record of {', '.join(missing)}; run "
                     "`dyna-robot reproduce` first")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as scratch:
        base = args.keep.resolve() if args.keep else Path(scratch)
        for seed in args.seeds:
            folder = base / f"seed_{seed}"
            if args.tabulate:
                records[seed] = read_records(folder, names)
                continue
            if args.only:
                code = rerun_some(args.only, seed, folder, args.jobs)
                if code != 0:
                    return code
                records[seed] = read_records(folder, names)
                continue
            print(f"master seed {seed}: dyna-robot reproduce --seed {seed} --out {folder}",
                  flush=True)
            code = cli.main(["reproduce", "--seed", str(seed), "--out", str(folder),
                             "--jobs", str(args.jobs)])
            if code != 0:
                print(f"reproduce --seed {seed} failed (exit {code})", file=sys.stderr)
                return code
            records[seed] = read_records(folder, names)
    table = stability_table(records)
    print_table(table)
    record = {**table, "wall_s": round(time.perf_counter() - t0, 1), "version": __version__}
    (FIGURES_DIR / "verdict_stability.json").write_text(json.dumps(record, indent=1) + "\n")
    return 0 if table["met"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
