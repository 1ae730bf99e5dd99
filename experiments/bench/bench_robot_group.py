"""Benchmark: what the robot group of experiments (``dyna-robot list``: group "robot")
costs on this machine, from what its committed full-scale runs recorded (the
wall time of the whole robot group on this machine).

An experiment made of runs (``runs/<name>/**/sweep/*.json``, one record per run with the
run's wall seconds and its metrics' CPU seconds) counts the sums of its runs'; one whose
runs are made outside a sweep (``runs/<name>/*/metrics.csv``) the sums of each run's last
metrics row; one without runs counts its JSON's ``runtime``. Runs were made one to three at a time
beside other work, so their wall seconds are inflated; the CPU seconds are not, and the
group's wall time with ``--jobs 2`` follows from them. Nothing is rerun: the figures are
the records'.

Usage: ``python experiments/bench/bench_robot_group.py``; writes
``figures/bench_robot_group.json``.
"""

from __future__ import annotations

import csv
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
        # each run's own CPU seconds (its last metrics row), where its record keeps them
        cpu = [r["result"]["rows"][-1].get("cpu_s") for r in records.values()
               if isinstance(r.get("result"), dict) and r["result"].get("rows")]
        return {"name": name, "runs": len(records), "seconds": sum(r["seconds"] for r in records.values()),
                "cpu_seconds": sum(cpu) if len(cpu) == len(records) and None not in cpu else None,
                "from": "the runs' records"}
    tables = sorted(folder.glob("*/metrics.csv")) if folder.is_dir() else []
    if tables:  # runs made one by one (no sweep): each run's last metrics row
        last = [rows[-1] for rows in (list(csv.DictReader(t.read_text().splitlines())) for t in tables) if rows]
        return {"name": name, "runs": len(last), "seconds": sum(float(r["wall_s"]) for r in last),
                "cpu_seconds": sum(float(r["cpu_s"]) for r in last), "from": "the runs' metrics"}
    runtime = record.get("runtime", {})
    wall = runtime.get("wall_s")
    return {"name": name, "runs": 0, "seconds": wall, "cpu_seconds": runtime.get("cpu_s"),
            "from": "the JSON's runtime" if wall is not None else "missing"}


def main() -> int:
    rows = [experiment_seconds(e.name) for e in all_experiments() if e.group == "robot"]
    total = sum(r["seconds"] for r in rows if r["seconds"] is not None)
    cpu = sum(r["cpu_seconds"] for r in rows if r["cpu_seconds"] is not None)
    for r in rows:
        shown = "missing" if r["seconds"] is None else f"{r['seconds'] / 60:7.1f} min"
        used = "" if r["cpu_seconds"] is None else f", {r['cpu_seconds'] / 60:6.1f} CPU-min"
        print(f"{r['name']:28s} {shown}{used}  ({r['runs']} runs; {r['from']})")
    # with --jobs 2 the runs share the two cores: the wall time is at least half the CPU
    # time, and each run computes slower while the other core is busy (bench_sweep: 1.39x
    # from two workers, not 2x), so about CPU / 1.39
    print(f"the robot group: {cpu / 3600:.2f} CPU-hours of runs ({total / 3600:.2f} hours of the runs' own "
          f"wall time, shared cores inflating it); with --jobs 2 about {cpu / 3600 / 1.39:.1f} hours of "
          f"wall time (at least {cpu / 7200:.1f})")
    (FIGURES_DIR / "bench_robot_group.json").write_text(json.dumps(
        {"experiments": rows, "total_seconds": total, "total_cpu_seconds": cpu,
         "wall_hours_jobs_2": cpu / 3600 / 1.39, "wall_hours_jobs_2_at_least": cpu / 7200}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
