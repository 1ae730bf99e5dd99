"""Benchmark: §4's cyclic training (``train_until``) of the report's network, the package's
generic kernel (``backprop_kernel``, loops over a tuple of layers) against the one written
out for two layers of weights with the layer sizes compiled in (``backprop_two_layers``,
which ``mlp.BackpropNetwork`` uses for one hidden layer), in one process.

The network is §4.3's world model: representation 4 (3 analog inputs: x, y, action;
2 binary outputs: "blocked", "reward"), 5 hidden tanh units, ETA = 0.05, MOM = 0.5,
``lanes`` independent lanes each holding ``tuples`` stored transitions of the 6 x 9 grid,
shown cyclically for ``cycles`` cycles (criterion 0, no plateau rule: every lane runs
every cycle, so each run does the same work). The two kernels run alternately from the
same starting weights, ``repeats`` times each; the ratio is of the medians. Every run's
weights, biases, momentum steps, cycles and stopping reasons must be bit-identical
(``np.array_equal``), else the script fails.

Usage: ``python experiments/bench/bench_cyclic_training.py [--lanes 50] [--tuples 1000]
[--cycles 20] [--repeats 5] [--out figures/bench_cyclic_training.json]``; the JSON is
written only with ``--out``.
"""

from __future__ import annotations

import argparse
import copy
import json
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from dyna_robot.report import backprop_kernel, backprop_two_layers
from dyna_robot.report.encodings import Representation
from dyna_robot.report.mlp import BackpropNetwork, _distinct_patterns


def stored_tuples(rep: Representation, lanes: int, tuples: int, rng: np.random.Generator):
    """``tuples`` random (x, y, action) -> (blocked, reward) patterns per lane, as §4.3's
    network stores them (its inputs and targets from ``Representation.encode_*``)."""
    x = np.zeros((lanes, tuples, rep.n_inputs))
    t = np.zeros((lanes, tuples, rep.n_outputs))
    for lane in range(lanes):
        cx, cy = rng.integers(0, rep.n_cols, tuples), rng.integers(0, rep.n_rows, tuples)
        a = rng.integers(0, 4, tuples)
        reward = np.where(rng.uniform(size=tuples) < 0.02, 1.0, 0.0)
        # a "blocked" share like the maze's: the next cell is the same cell
        blocked = rng.uniform(size=tuples) < 0.3
        nx, ny = np.where(blocked, cx, np.minimum(cx + 1, rep.n_cols - 1)), cy
        x[lane] = rep.encode_inputs(cx, cy, a)
        t[lane] = rep.encode_targets(cx, cy, a, reward, nx, ny)
    return x, t


def run(train_until, net: BackpropNetwork, x, t, lengths, cycles: int):
    """One ``train_until`` (a kernel's) of ``net`` (a copy): (seconds, the copy, cycles,
    stopped)."""
    net = copy.deepcopy(net)
    active = np.arange(x.shape[1])[None, :] < lengths[:, None]
    check = _distinct_patterns(x, t, lengths)
    shown = np.zeros(net.n_lanes, dtype=np.int64)
    stopped = np.full(net.n_lanes, backprop_kernel.CAP, dtype=np.int64)
    arrays = net._kernel_arrays()
    start = time.perf_counter()
    train_until(*arrays, x, t, active, *check, cycles, 0.0, 0, 0.0, shown, stopped,
                       net._logistic_lanes())
    return time.perf_counter() - start, net, shown, stopped


def identical(a, b) -> bool:
    (_, na, ca, sa), (_, nb, cb, sb) = a, b
    learned = ("weights", "biases", "weight_steps", "bias_steps")
    return (np.array_equal(ca, cb) and np.array_equal(sa, sb)
            and all(np.array_equal(u, v, equal_nan=True)
                    for name in learned for u, v in zip(getattr(na, name), getattr(nb, name))))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lanes", type=int, default=50)
    parser.add_argument("--tuples", type=int, default=1000, help="stored tuples per lane")
    parser.add_argument("--cycles", type=int, default=20, help="cycles per training")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per kernel")
    parser.add_argument("--out", type=Path, help="write the measurements here (JSON)")
    args = parser.parse_args()
    if min(args.lanes, args.tuples, args.cycles, args.repeats) < 1:
        parser.error("--lanes, --tuples, --cycles and --repeats must be >= 1")
    rep = Representation(4)
    rng = np.random.default_rng(0)
    x, t = stored_tuples(rep, args.lanes, args.tuples, rng)
    net = BackpropNetwork(rep.n_inputs, (5,), rep.n_outputs, args.lanes, rng, eta=0.05,
                          momentum=0.5)
    lengths = np.full(args.lanes, args.tuples, dtype=np.int64)
    kernels = {"generic": backprop_kernel.train_until,
               "two_layers": backprop_two_layers.train_until}
    for kernel in kernels.values():  # compile (or load from the cache) outside the timing
        run(kernel, net, np.ascontiguousarray(x[:, :2]), np.ascontiguousarray(t[:, :2]),
            np.full(args.lanes, 2), 1)
    times = {name: [] for name in kernels}
    for _ in range(args.repeats):  # alternately, so a busy machine slows both alike
        results = {}
        for name, kernel in kernels.items():
            results[name] = run(kernel, net, x, t, lengths, args.cycles)
            times[name].append(results[name][0])
        if not identical(results["generic"], results["two_layers"]):  # not one bit apart
            print("FAIL: the two kernels' results differ", file=sys.stderr)
            return 1
    per_cycle = {name: statistics.median(v) / args.cycles for name, v in times.items()}
    ratio = per_cycle["generic"] / per_cycle["two_layers"]
    for name in kernels:
        print(f"{name:>10}: {1e3 * per_cycle[name]:.2f} ms per cycle of {args.lanes} lanes x "
              f"{args.tuples} tuples (runs: {', '.join(f'{s:.3f}' for s in times[name])} s)")
    print(f"ratio generic / two_layers: {ratio:.2f}x; results bit-identical in every run")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({
            "lanes": args.lanes, "tuples": args.tuples, "cycles": args.cycles,
            "repeats": args.repeats, "seconds": times,
            "per_cycle_s": per_cycle, "ratio": ratio, "bit_identical": True,
            "machine": platform.platform()}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
