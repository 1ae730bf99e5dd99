"""Report Fig. 1: "Dyna architecture" (reprinted from Sutton 1990).

The report (§1) names three components -- the world model, the policy and the evaluation
function -- around the world itself, and replaces policy plus evaluation function by
Q-learning. This script draws that architecture with each block labelled by the part of
this package that implements it, so the picture is also a map of the code: every agent
is ``dyna.run_dyna`` with these parts plugged in.
"""

from __future__ import annotations

import importlib

from dyna_robot.stats import intervals
from dyna_robot.infra.experiment import UNTESTABLE, Experiment, claim, main

BLOCKS = {
    # name: (x, y, code that implements it)
    # (each block names the protocol of the loop's part first, then the report's class)
    "World": (0.5, 0.85, "loop_parts.World / worlds.grid.GridWorld"),
    "World model": (0.17, 0.45, "loop_parts.WorldModel / report.table_model.TableModel / "
                                "report.table_model.PerfectModel"),
    "Policy": (0.85, 0.45, "report.policies.Boltzmann (report §1 step 3)"),
    "Evaluation function\n(Q-hat, eq. (1))": (0.5, 0.1, "loop_parts.Learner / report.tabular.TabularQ"),
}
ARROWS = [
    ("Policy", "World", "action a (real)"),
    ("World", "World model", "x, a, r, x' (learned)"),
    ("World", "Evaluation function\n(Q-hat, eq. (1))", "real experience"),
    ("World model", "Evaluation function\n(Q-hat, eq. (1))", "N hypothetical experiences"),
    ("Evaluation function\n(Q-hat, eq. (1))", "Policy", "Q-hat(x, .)"),
]


def run(args) -> dict:
    names = [n.split(" (")[0] for _, _, code in BLOCKS.values() for n in code.split(" / ")]
    return {
        "config": {},
        "series": {"blocks": {k: {"x": x, "y": y, "code": code} for k, (x, y, code) in BLOCKS.items()},
                   "arrows": [list(a) for a in ARROWS]},
        "claims": [three_components_around_the_world(names + ["dyna.run_dyna"])],
    }


def plot(record: dict, path):
    from dyna_robot.infra.plotting import save, subplots

    blocks, arrows = record["series"]["blocks"], record["series"]["arrows"]
    fig, axes = subplots(width=7.0, height=4.6)
    ax = axes[0, 0]
    ax.set_axis_off()
    for name, b in blocks.items():
        code = b["code"].replace(" / ", "\n")
        ax.text(b["x"], b["y"], f"{name}\n[{code}]", ha="center", va="center", fontsize=8.5,
                bbox=dict(boxstyle="round,pad=0.6", facecolor="#eef3fb", edgecolor="#1f77b4"))
    for src, dst, label in arrows:
        a, b = blocks[src], blocks[dst]
        ax.annotate("", xy=(b["x"], b["y"]), xytext=(a["x"], a["y"]),
                    arrowprops=dict(arrowstyle="-|>", color="0.3", shrinkA=28, shrinkB=28, lw=1.2))
        ax.text((a["x"] + b["x"]) / 2, (a["y"] + b["y"]) / 2, label, fontsize=7.5, color="0.2",
                ha="center", va="center", bbox=dict(facecolor="white", edgecolor="none", pad=1))
    ax.set_xlim(-0.1, 1.1)
    ax.set_ylim(-0.05, 1.0)
    ax.set_title("Fig. 1: the Dyna architecture, as the code names it (loop: dyna.run_dyna)")
    save(fig, path)


# -- the structural check -------------------------------------------------------------------
def resolves(dotted: str) -> bool:
    """Whether ``module.Name`` exists in dyna_robot (so the diagram names real code)."""
    module, _, name = dotted.rpartition(".")
    try:
        return hasattr(importlib.import_module(f"dyna_robot.{module}"), name)
    except ImportError:
        return False


#
# The report's Fig. 1 is a diagram ("Dyna architecture", reprinted from Sutton 1990): it
# makes no claim a run could test, so its verdict is "untestable". What is checked is the
# code's structure -- every block names a class of the package -- and a missing one is an
# error, not a verdict: the diagram would name code that is not there.


def three_components_around_the_world(names) -> dict:
    """Dyna's three components around the world (report §1): a structural check."""
    missing = [n for n in names if not resolves(n)]
    if missing:
        raise RuntimeError(f"Fig. 1 names code that does not exist: {', '.join(missing)}")
    return claim(
        "Dyna has three main components -- world model, policy and evaluation function -- "
        "around the world (report §1); Q-learning stands in for policy plus evaluation.",
        UNTESTABLE,
        "the report's Fig. 1 is a diagram and makes no testable claim; the structure check "
        f"passed: each block is named by the class implementing it, and all {len(names)} names "
        f"({', '.join(names)}) exist in the package",
        measure=intervals.exact(len(names), unit="names that exist", why="the code's structure"),
        role="structural check")


EXPERIMENT = Experiment(
    name="fig_1_dyna_architecture", report_figure="Fig. 1",
    title="The Dyna architecture, each block named by the code that implements it",
    run=run, plot=plot, minutes=0.02,
)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
