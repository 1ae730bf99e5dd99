"""Benchmark: what the robot group of experiments (``dyna-robot list``: group "robot")
costs on this machine, from what its committed full-scale runs recorded (issue 20: "the
README gives the wall time of the whole robot group on this machine").

An experiment made of runs (``runs/<name>/**/sweep/*.json``, one record per run with the
run's wall seconds) counts the sum of its runs' seconds; one without runs counts its
JSON's ``runtime.wall_s``. Runs were made one or two at a time on the two cores, often
beside other work, so a run's seconds are those of a shared core; the group's wall time
with ``--jobs 2`` is about half the sum. Nothing is rerun: the figures are the records'.

Usage: ``python experiments/bench/bench_robot_group.py``; writes
``figures/bench_robot_group.json``.
"""

from __future__ import annotations

import json

from dyna_robot.infra.experiment import FIGURES_DIR
from dyna_robot.infra.registry import all_experiments
from dyna_robot.infra.sweep import load_records


def experiment_seconds(name: str) -> dict:
    """One experiment's recorded cost: its runs' seconds, or its JSON's wall seconds."""
    folder = FIGURES_DIR / "runs" / name
    records = {}  # every sweep folder under the experiment's runs (one per task for some)
    for sweep in sorted(folder.rglob("sweep")) if folder.is_dir() else []:
        records.update({f"{sweep}/{k}": v for k, v in load_records(sweep).items()})
    path = FIGURES_DIR / f"{name}.json"
    record = json.loads(path.read_text()) if path.exists() else {}
    if records:
        return {"name": name, "runs": len(records), "seconds": sum(r["seconds"] for r in records.values()),
                "from": "the runs' records"}
    wall = record.get("runtime", {}).get("wall_s")
    return {"name": name, "runs": 0, "seconds": wall, "from": "the JSON's runtime" if wall is not None else "missing"}


def main() -> int:
    rows = [experiment_seconds(e.name) for e in all_experiments() if e.group == "robot"]
    total = sum(r["seconds"] for r in rows if r["seconds"] is not None)
    for r in rows:
        shown = "missing" if r["seconds"] is None else f"{r['seconds'] / 60:7.1f} min"
        print(f"{r['name']:28s} {shown}  ({r['runs']} runs; {r['from']})")
    print(f"the robot group: {total / 3600:.2f} hours of runs, about {total / 7200:.2f} hours of wall time "
          "with --jobs 2 on the two cores")
    (FIGURES_DIR / "bench_robot_group.json").write_text(json.dumps(
        {"experiments": rows, "total_seconds": total, "wall_hours_jobs_2": total / 7200}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
