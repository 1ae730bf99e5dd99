"""Benchmark: CPU seconds per real step of the default MBPO configuration (the
target: <= 0.15 on this 2-core machine, one torch thread; the reference configuration
costs about 0.5 s), beside model-free SAC at the same G and at G = 1, measured in the
same run. Steady state: after the random-action start, with the rollout length already
at its maximum k (the dearest part of the schedule).

Usage: ``python experiments/bench/bench_mbpo.py [--steps 1500] [--device cpu]``; writes
``figures/bench_mbpo.json``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time

from dyna_robot.infra.experiment import FIGURES_DIR
from dyna_robot.mbpo import MBPOConfig, train

TARGET = 0.15


def cpu_per_step(config: MBPOConfig, label: str) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        wall = time.perf_counter()
        rows = train(config, seed=0, out_dir=folder, progress=False, label=label)["rows"]
        wall = time.perf_counter() - wall
    # from the first measurement after the random start to the end: the learning phase
    start = next(r for r in rows if r["step"] >= config.init_steps)
    end = rows[-1]
    steps = end["step"] - start["step"]
    return {"label": label, "cpu_s_per_step": (end["cpu_s"] - start["cpu_s"]) / steps,
            "wall_s_per_step": (end["wall_s"] - start["wall_s"]) / steps, "steps": steps,
            "total_wall_s": wall}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1500, help="real steps per configuration")
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args()
    default = MBPOConfig()
    k = default.rollout_max_length
    # evaluation is part of the measured time (every eval_every steps, as in a real run)
    common = dict(total_steps=args.steps, checkpoint_every=0, device=args.device)
    configs = {
        f"MBPO (default, k = {k})": MBPOConfig(**common, rollout_min_length=k),
        f"SAC, G = {default.updates_per_step}": MBPOConfig(**common, use_model=False),
        "SAC, G = 1": MBPOConfig(**common, use_model=False, updates_per_step=1),
    }
    results = []
    for label, config in configs.items():
        r = cpu_per_step(config, label)
        results.append(r)
        print(f"{label:24s} {r['cpu_s_per_step']:.3f} CPU-s per real step "
              f"({r['wall_s_per_step']:.3f} wall-s, {r['steps']} steps after the random start)")
    mbpo = results[0]["cpu_s_per_step"]
    verdict = "met" if mbpo <= TARGET else "MISSED"
    print(f"MBPO: {mbpo:.3f} CPU-s per real step, target <= {TARGET}: {verdict}; "
          f"{20000 * mbpo / 3600:.2f} h for a 20 000-step run; the model's share over SAC at "
          f"the same G: {mbpo - results[1]['cpu_s_per_step']:.3f} s per step")
    out = FIGURES_DIR / "bench_mbpo.json"
    out.write_text(json.dumps({"target_cpu_s_per_step": TARGET, "verdict": verdict,
                               "device": args.device, "results": results}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
