"""The package's contrast network on the report's §4.3 and §6 questions (ours).

The report's world-model network (representation 4, 5 hidden units, ETA 0.05, MOM 0.5)
fits its data poorly in this package: shown each sample once it answers "the robot always
moves" nearly everywhere. To tell "this network cannot learn the maze" from "a network
cannot", the package built a contrast network that fits its data: representation 3,
30 hidden units, every stored tuple cyclically until the error criterion, at most 20
cycles (``TRAINED_NETWORK`` in ``dyna_robot/report/neural_dyna.py``). The report never
ran it, so no verdict on a report claim rests on it: it runs here, outside `dyna-robot
reproduce` (its group is "sensitivity"), through the report scripts' own code, on their
own questions:

* ``sec_4_3_neural_dyna``: the model ignores some obstacles ("oblivious"), the second
  trial corrects it where the robot bumped ("self-correcting"), the second trial is
  usually longer, the third usually near-optimal;
* ``fig_4_10_path_length_vs_p``: the deterministic world is the worst, noise helps, and
  the report's explanation (noise lengthens the first walk, which trains a better model);
* ``fig_4_11_policy_maps``: the policy map after 1, 2 and 5 trials;
* ``sec_4_3_model_errors``: the model is corrected where it matters for the optimal path;
* ``table_vs_network``: the contrast network answers untried pairs better than "the
  robot always moves", and it improves on the lookup table.

Each source script's ``run(args, agents=CONTRAST_AGENTS)`` makes the runs, with the source's run
counts, rules and seeds; every claim is marked "(ours)". The JSON's ``series`` and
``config`` hold each source's record under its name; the figure is the §4.3 one for the
contrast network, with one more PNG per other source (``contrast_network_<source>.png``).

Run it by name: ``python experiments/contrast_network.py`` (about 5 CPU-minutes;
``--quick``, under a minute).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dyna_robot.infra.experiment import Experiment, main
from dyna_robot.infra.registry import contrast_agents, experiment

SOURCES = ("sec_4_3_neural_dyna", "fig_4_10_path_length_vs_p", "fig_4_11_policy_maps",
           "sec_4_3_model_errors", "table_vs_network")


def source_args(args) -> argparse.Namespace:
    """The arguments a source script's ``run`` reads, at its own default sizes."""
    return argparse.Namespace(quick=args.quick, seed=args.seed, runs=None, trials=None,
                              checkpoint_dir=None,
                              trust_checkpoints=getattr(args, "trust_checkpoints", False))


def run_source(name: str, args) -> dict:
    """One source script's record for the contrast network alone."""
    return experiment(name).run(source_args(args), agents=contrast_agents(name))


def run(args) -> dict:
    series, configs, claims, timing = {}, {}, [], {}
    for name in SOURCES:
        record = run_source(name, args)
        for c in record["claims"]:
            if c.get("role") != "ours":
                raise AssertionError(f"{name}: a contrast-network claim not marked ours: {c['claim']}")
            claims.append(dict(c, claim=f"[{name}] {c['claim']}"))
        series[name], configs[name] = record["series"], record["config"]
        if "timing" in record:
            timing[name] = record["timing"]
    return {"series": series, "claims": claims, "config": {"sources": configs},
            **({"timing": timing} if timing else {})}


def plot(record, path):
    path = Path(path)
    for name in SOURCES:
        if name not in record["series"]:
            continue
        sub = {"series": record["series"][name], "config": record["config"]["sources"][name]}
        target = path if name == SOURCES[0] else path.with_name(f"{path.stem}_{name}{path.suffix}")
        experiment(name).plot(sub, target)


EXPERIMENT = Experiment(
    name="contrast_network", report_figure="— (ours)",
    title="The package's contrast network (trained to criterion) on the §4.3 and §6 questions",
    run=run, plot=plot, group="sensitivity", minutes=5.0, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
