"""What the report's §4.1-4.2 network-fitting scripts share (``fig_4_1_representations``,
``fig_4_2_hidden_units``, ``fig_4_5_step_size``, ``fig_4_8_momentum``,
``sec_4_2_hidden_layers``, ``sec_4_2_sample_size``, ``sec_4_2_noisy_samples``, and
``network_choices``): their seeds and cycles from the command line, the configuration
their JSON keeps, and the figure of their error curves. The fitting itself is
``report.model_fitting``'s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..report.model_fitting import N_TEST, NetworkSetting
from .plotting import PALETTE, band, save, subplots

# DEVIATION: the report does not say how many cycles its plots span or how many runs
# they average; we train 1000 cycles (100 000 pattern presentations at SAMPLES = 100)
# on 30 seeds (at 10, the intervals of several §4.1-4.2 claims straddled their thresholds
# and their verdicts changed with the master seed).
FULL_SEEDS, FULL_CYCLES = 30, 1000
QUICK_SEEDS, QUICK_CYCLES = 3, 60


def add_network_arguments(parser, full_seeds: int = FULL_SEEDS) -> None:
    parser.add_argument("--seeds", type=int, default=None,
                        help=f"training sets (seeds) per setting (default {full_seeds}; "
                             f"{QUICK_SEEDS} with --quick)")
    parser.add_argument("--cycles", type=int, default=None,
                        help=f"training cycles (default {FULL_CYCLES}; {QUICK_CYCLES} with --quick)")


def network_scale(args, full_cycles: int = FULL_CYCLES, full_seeds: int = FULL_SEEDS) -> tuple[int, int]:
    """(seeds, cycles) from the command line, with the full and --quick defaults."""
    seeds = args.seeds if args.seeds is not None else (QUICK_SEEDS if args.quick else full_seeds)
    cycles = args.cycles if args.cycles is not None else (
        min(QUICK_CYCLES, full_cycles) if args.quick else full_cycles)
    if seeds < 2 or cycles < 2:
        raise ValueError(f"--seeds and --cycles must be >= 2, got {seeds}, {cycles}")
    return seeds, cycles


def setting_config(settings: list[NetworkSetting], seeds: int, cycles: int) -> dict:
    return {"settings": [vars(s) for s in settings], "seeds": seeds, "cycles": cycles,
            "test_samples": N_TEST, "world": "Fig. 2 maze, P = 1, goal reward +1, bump reward -1"}


ERROR_PANELS = (("train_err", "train err (squared)"), ("test_err", "test err (squared)"),
                ("train_miss", "train miss (share wrong after rounding)"),
                ("test_miss", "test miss (share wrong after rounding)"),
                ("weight_rms", "RMS weight"), ("saturation", "saturated hidden units (|a| > 0.95)"))


def error_curve_panels(record: dict, path: Path, title: str, labels: list[str] | None = None,
                       legend_title: str = ""):
    """The four error curves of report Figs. 4.2-4.9, plus weight size and saturation,
    one line per network setting (median over seeds, 25-75% band), against training cycles."""
    series = record["series"]
    labels = labels or [k for k in series if k != "cycles"]
    cycles = np.asarray(series["cycles"])
    fig, axes = subplots(3, 2, width=9.0, height=9.0)
    for ax, (measure, name) in zip(axes.ravel(), ERROR_PANELS):
        for color, label in zip(PALETTE, labels):
            m = series[label][measure]
            band(ax, cycles, m["median"], m["p25"], m["p75"], label, color)
        if measure == "train_err" and "reference train err" in series[labels[0]]:
            ref = series[labels[0]]["reference train err"]["best constant output"]
            line = ax.axhline(np.median(ref), color="0.3", ls=":", lw=1,
                              label="reference: best constant output")
            ax.add_artist(ax.legend(handles=[line], fontsize=7, loc="upper right"))
        if measure == "test_miss" and "reference test miss" in series[labels[0]]:
            ref = series[labels[0]]["reference test miss"]
            lines = [ax.axhline(np.mean(ref[key]), color="0.3", ls=style, lw=1,
                                label=f"reference: {key}")
                     for key, style in (("always moves", ":"), ("lookup table", "--"))]
            ax.legend(handles=lines, fontsize=7)
        ax.set_title(name)
        ax.set_xlabel("training cycle")
        ax.set_xscale("symlog", linthresh=10)
        ax.set_xlim(0, cycles[-1])
    axes[0, 0].legend(title=legend_title, loc="center right")
    n_seeds = len(series[labels[0]]["train_err"]["final"])
    fig.suptitle(f"{title}  ({n_seeds} seeds; line: median, band: 25-75%)", fontsize=10)
    save(fig, path)
