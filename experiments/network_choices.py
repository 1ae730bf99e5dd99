"""What the report leaves open about its network, measured: the §4.3 verdicts and the
§4.1-4.2 test errors of the report's network under each choice, one changed at a time.

The report's world-model network is fixed by §4.2 (representation 4, 5 hidden units,
ETA 0.05, MOM 0.5), but not the choices under it, which the package made (see
``report/mlp.py``, ``report/encodings.py``, ``report/neural_model.py``):

* the unit function: "sigmoidal transfer functions were used for all units" (§4.1); the
  package uses tanh with -1/+1 targets; a 1990 backprop network most often used the
  logistic sigmoid with 0/1 targets, or 0.1/0.9;
* the analog inputs' scale: not given; the package scales them to [0, 1]; here also
  [-1, 1] and the raw cell indices;
* the initial weights: not given; the package draws them uniformly from +-0.5; here also
  +-0.1 and +-1;
* the momentum term between trainings (after each trial): not given; the package keeps
  it (one network trained on and on); here also reset to 0 at each training.

For each setting, with every other choice at the package's, the script runs the report's
network in the §4.3 system under both training schedules -- each sample shown once
(``REPORT_NETWORK``) and the report's §4 procedure, every stored tuple cyclically until
the error criterion (``REPORT_NETWORK_S4``) -- and decides the four §4.3 claims with the
rules of ``experiments/sec_4_3_neural_dyna.py`` (its functions, imported): the model
ignores some obstacles and the robot runs into them ("oblivious"), the second trial
corrects the model where it bumped ("self-correcting"), the second trial is usually
longer, the third usually near-optimal. It also fits the network to the §4.2 random-walk
samples (``report/model_fitting.py``) and measures the Fig. 4.1 test errors of
representation 4 (and 3, for the Fig. 4.1 comparison) under each setting.

Claims (ours: the report asks none of these questions): for each choice, "the §4.3
verdicts do not depend on it": reproduced where no verdict differs from the package
default's under any setting and schedule, not reproduced where one differs decisively
(between two decided verdicts: reproduced, partly, not reproduced), inconclusive where a
verdict moves only to or from inconclusive. Each §4.3 verdict is decided on its own 95%
interval, as in ``sec_4_3_neural_dyna``.

The JSON's ``sensitivity`` block holds, per choice, per setting and per schedule, each
§4.3 claim's verdict, measure (value, 95% interval, n) and whether it differs from the
default's, and per setting the Fig. 4.1 test errors with their intervals. Its
``ablations`` hold one diagnosis (two changes at once, so no claim): tanh and the logistic
sigmoid under the §4 procedure without its plateau stop, which is ours.

300 runs per setting and schedule, 100 per ablation, 30 seeds x 1000 cycles for the fit.
Not part of ``dyna-robot reproduce`` (its group is "sensitivity"): run it by name,
``python experiments/network_choices.py`` (about 5 CPU-minutes; ``--quick``, 15 s).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from dyna_robot.infra.network_fitting import add_network_arguments, network_scale
from dyna_robot.stats import intervals
from dyna_robot.infra.experiment import (INCONCLUSIVE, NOT_REPRODUCED, REPRODUCED, TESTED,
                                         Experiment, Progress, claim, main)
from dyna_robot.stats.paired import paired_difference
from dyna_robot.infra.neural_dyna_claims import story_claims
from dyna_robot.infra.plotting import PALETTE, save, subplots
from dyna_robot.infra.rules import sized, sized_arg
from dyna_robot.report.encodings import TARGET_CODES
from dyna_robot.report.model_fitting import NetworkSetting, fit_networks
from dyna_robot.report.neural_dyna import REPORT_NETWORK, REPORT_NETWORK_S4, run_agent
from dyna_robot.worlds import GridWorld

# the choices, each an option of ``AgentSetting`` / ``NetworkSetting`` with its settings;
# the first setting of each is the package's (the default every other setting is compared to)
CHOICES = {
    "unit function": ("units", (
        ("tanh", "tanh, targets -1/+1 (package)"),
        ("logistic", "logistic, targets 0/1"),
        ("logistic_0.1_0.9", "logistic, targets 0.1/0.9"))),
    "analog input scaling": ("input_scale", (
        ("unit", "inputs in [0, 1] (package)"),
        ("bipolar", "inputs in [-1, 1]"),
        ("raw", "raw cell indices"))),
    "initial weights": ("init_range", (
        (0.5, "weights +-0.5 (package)"),
        (0.1, "weights +-0.1"),
        (1.0, "weights +-1"))),
    "momentum between trainings": ("momentum_between", (
        ("kept", "momentum kept (package)"),
        ("reset", "momentum reset"))),
}

SCHEDULES = {"each sample once": REPORT_NETWORK, "§4 procedure": REPORT_NETWORK_S4}
CLAIMS = ("oblivious", "self-correcting", "trial 2 longer", "trial 3 near-optimal")
# 3 trials: the §4.3 claims read trials 1-3 only
TRIALS = 3
RUNS = 300  # per setting and schedule: a share near 1/2 has a Wilson interval of about +-6 points
QUICK_RUNS = 4
# a diagnosis beside the claims (two changes at once, so no claim): the §4 procedure's
# plateau stop (ours: no fall of 0.2 points of the training miss in 100 cycles) might end a
# slow network's trainings early; without it each training runs to the criterion or to the
# cap of 1000 cycles. 100 runs each, for the package's tanh and for the logistic sigmoid.
ABLATION_RUNS, QUICK_ABLATION_RUNS = 100, 2


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=None,
                        help=f"runs per setting and schedule (default {RUNS}; {QUICK_RUNS} "
                             "with --quick)")
    add_network_arguments(parser)


def settings():
    """(choice, value, label) of every setting, the package default first and once."""
    out = [(None, None, "package default")]
    for choice, (_, values) in CHOICES.items():
        out += [(choice, value, label) for value, label in values[1:]]
    return out


def _key(choice, value) -> str:
    return "default" if choice is None else f"{CHOICES[choice][0]}={value}"


# -- the §4.3 system under each setting -------------------------------------------------------

def story(agent, world, runs: int, seed: int, label: str):
    """(the four §4.3 claims, further measures, steps per run and trial) for ``agent`` over
    ``runs`` runs (the measures of ``sec_4_3_neural_dyna.run``). Every setting starts from
    the same generator state, so settings are compared on common random numbers."""
    result = run_agent(agent, world, runs, TRIALS, np.random.default_rng(seed),
                       progress=Progress(f"network_choices {label}"))
    m = result["measures"]
    # bumps in trial t at pairs the model before trial t (untrained for t = 1) got wrong
    before = np.concatenate([m["untrained_wrong"][:1], m["wrong"][:-1]])
    m["ignored_bumps"] = (m["bumps"] * before).sum(axis=(2, 3))
    always = float(world.bumps[world.nonterminal_states].mean())
    claims = story_claims(agent.label, result["steps"], m, always, seed)
    extra = {"model wrong after trial 1": intervals.mean(m["wrong_share"][0], seed,
                                                          unit="share of pairs")
             if runs >= 2 else intervals.exact(float(m["wrong_share"][0].mean()),
                                               why="fewer than 2 runs"),
             "median steps per trial": np.median(result["steps"], axis=0)}
    return claims, extra, result["steps"]


def verdict_change(default: str, other: str) -> str:
    """"same"; "decisive" (two decided verdicts that differ); "undecided" (a move to or
    from inconclusive or untestable)."""
    if default == other:
        return "same"
    return "decisive" if default in TESTED and other in TESTED else "undecided"


def _claim_entry(c: dict) -> dict:
    return {"verdict": c["verdict"], "value": c.get("value"), "interval": c.get("interval"),
            "n": c.get("n"), "unit": c.get("measure", {}).get("unit")}


# -- the §4.1-4.2 fit under each setting ------------------------------------------------------

def fit_settings():
    """The NetworkSettings of the fit: rep. 4 under every setting, rep. 3 under every
    setting that changes it (binary inputs have no analog scale), the default first."""
    out = []
    for choice, value, _ in settings():
        if choice == "momentum between trainings":
            continue  # the §4.2 protocol is one training: nothing carries between trainings
        option = {} if choice is None else {CHOICES[choice][0]: value}
        for rep in (4, 3):
            if rep == 3 and choice == "analog input scaling":
                continue
            out.append((choice, value, rep, NetworkSetting(representation=rep,
                                                           label=f"{_key(choice, value)} rep {rep}",
                                                           **option)))
    return out


def _in_bipolar_units(err: np.ndarray, units: str) -> np.ndarray:
    """A squared error in the units of -1/+1 targets: 0/1 targets have a quarter of it."""
    low, high = TARGET_CODES[units]
    return err / ((high - low) / 2) ** 2


def fit_measures(curves, rows: dict, seed: int) -> dict:
    """Per (choice, value): rep. 4's final test miss and test error, and rep. 3 - rep. 4
    (test and training error, paired over the seeds' walks)."""
    out = {}
    for (choice, value), (i4, i3) in rows.items():
        s4, s3 = curves.settings[i4], curves.settings[i3]
        test4 = _in_bipolar_units(curves.test_err[i4, :, -1], s4.units)
        test3 = _in_bipolar_units(curves.test_err[i3, :, -1], s3.units)
        train4 = _in_bipolar_units(curves.train_err[i4, :, -1], s4.units)
        train3 = _in_bipolar_units(curves.train_err[i3, :, -1], s3.units)
        unit = "squared error in units of -1/+1 targets"
        out[(choice, value)] = {
            "rep. 4 test miss": intervals.mean(curves.test_miss[i4, :, -1], seed, unit="test miss"),
            "rep. 4 test error": intervals.mean(test4, seed, unit=unit),
            "rep. 3 - rep. 4 test error": intervals.difference(
                paired_difference(test3, test4, seed), unit=unit),
            "rep. 3 - rep. 4 training error": intervals.difference(
                paired_difference(train3, train4, seed), unit=unit),
            "rep. 3 test miss": intervals.mean(curves.test_miss[i3, :, -1], seed, unit="test miss")}
    return out


def sensitivity_block(table: dict, fit: dict) -> dict:
    """The JSON's ``sensitivity``: per choice, per setting (the default's entry under
    every choice), per schedule the §4.3 claims and measures; per setting the fit's."""
    default = {o: vals[0][0] for o, vals in CHOICES.values()}
    block = {"default": default, "schedules": {k: v.label for k, v in SCHEDULES.items()},
             "claims": list(CLAIMS), "choices": {}}
    for choice, (option, values) in CHOICES.items():
        per_setting = {}
        for i, (value, label) in enumerate(values):
            key = (None, None) if i == 0 else (choice, value)
            entry = {"label": label, "value": value, "default": i == 0,
                     "schedules": table[key[0]][key[1]]}
            entry["fig_4_1"] = fit.get(key, {"not applicable": "the §4.2 protocol is one "
                                             "training: nothing carries between trainings"})
            per_setting[str(value)] = entry
        block["choices"][choice] = {"option": option, "settings": per_setting}
    return block


def run(args) -> dict:
    runs = sized_arg(args, "runs", quick=QUICK_RUNS, full=RUNS, least=1)
    seeds, cycles = network_scale(args)
    world = GridWorld(p=1.0, bump_reward=-1.0)  # §4.1: walls and obstacles give -1
    # the §4.3 system under every setting and schedule
    table, series = {}, {}
    for choice, value, label in settings():
        option = {} if choice is None else {CHOICES[choice][0]: value}
        table.setdefault(choice, {})[value] = {}
        for schedule, base in SCHEDULES.items():
            agent = replace(base, **option)
            claims, extra, steps = story(agent, world, runs, args.seed, f"{label}, {schedule}")
            entry = {"claims": {name: _claim_entry(c) for name, c in zip(CLAIMS, claims)},
                     "model wrong after trial 1": extra["model wrong after trial 1"],
                     "median steps per trial": extra["median steps per trial"]}
            table[choice][value][schedule] = entry
            series[f"{_key(choice, value)}, {schedule}"] = {"steps": steps}
    for choice in table:
        for value in table[choice]:
            for schedule, entry in table[choice][value].items():
                for name, c in entry["claims"].items():
                    c["differs from default"] = verdict_change(
                        table[None][None][schedule]["claims"][name]["verdict"], c["verdict"])
    # the §4.2 fit under every setting: every setting sees the same walks, seed by seed
    fits = fit_settings()
    curves = fit_networks([s for *_, s in fits], seeds, cycles, np.random.default_rng(args.seed),
                          progress=Progress("network_choices fit"))
    index = {(c, v, r): i for i, (c, v, r, _) in enumerate(fits)}
    rows = {}
    for choice, value, _ in settings():
        if choice == "momentum between trainings":
            continue
        i4 = index[(choice, value, 4)]
        i3 = index.get((choice, value, 3), index[(None, None, 3)])  # rep. 3 has no analog scale
        rows[(choice, value)] = (i4, i3)
    fit = fit_measures(curves, rows, args.seed)
    claims = [does_not_depend_on(choice, table) for choice in CHOICES]
    ablation_runs = sized(args, quick=QUICK_ABLATION_RUNS, full=ABLATION_RUNS)
    ablations = {}
    for units in ("tanh", "logistic"):
        agent = replace(REPORT_NETWORK_S4, units=units, patience=None)
        got, extra, _ = story(agent, world, ablation_runs, args.seed,
                              f"{units}, §4 procedure without the plateau stop")
        ablations[f"§4 procedure without the plateau stop (at most 1000 cycles), {units}"] = {
            "runs": ablation_runs,
            "claims": {name: _claim_entry(c) for name, c in zip(CLAIMS, got)},
            "model wrong after trial 1": extra["model wrong after trial 1"],
            "median steps per trial": extra["median steps per trial"]}
    return {"claims": claims, "series": series, "ablations": ablations,
            "sensitivity": sensitivity_block(table, fit),
            "config": {"runs": runs, "trials": TRIALS, "fit_seeds": seeds, "fit_cycles": cycles,
                       "schedules": {k: vars(v) for k, v in SCHEDULES.items()},
                       "choices": {c: {"option": o, "settings": [v for v, _ in vals],
                                       "labels": [lab for _, lab in vals]}
                                   for c, (o, vals) in CHOICES.items()},
                       "world": "Fig. 2 maze, P = 1, bump -1",
                       "fit": "the §4.2 protocol (SAMPLES = 100, 500 test samples), rep. 4 and 3, "
                              "5 hidden, ETA 0.05, MOM 0.5; errors in units of -1/+1 targets"}}


# -- the figure ---------------------------------------------------------------------------

VERDICT_COLORS = {"reproduced": PALETTE[2], "partly": PALETTE[4], "not reproduced": PALETTE[1],
                  "inconclusive": "0.55", "untestable": "0.8"}
THRESHOLDS = {"oblivious": 0.5, "self-correcting": 0.0, "trial 2 longer": 0.5,
              "trial 3 near-optimal": 0.5}


def _rows(block: dict):
    """(label, (choice, value key)) of every setting, the default first."""
    rows = [("package default", None, None)]
    for choice, c in block["choices"].items():
        for key, s in c["settings"].items():
            if not s["default"]:
                rows.append((s["label"], choice, key))
    return rows


def plot(record, path):
    block = record["sensitivity"]
    rows = _rows(block)
    first = next(iter(block["choices"]))

    def entry(choice, key):
        if choice is None:
            settings_ = block["choices"][first]["settings"]
            return next(s for s in settings_.values() if s["default"])
        return block["choices"][choice]["settings"][key]

    schedules = list(block["schedules"])
    fig, axes = subplots(len(CLAIMS) + 1, len(schedules), width=12.0, height=13.0)
    y = np.arange(len(rows))[::-1]
    for col, schedule in enumerate(schedules):
        for r, name in enumerate(CLAIMS):
            ax = axes[r, col]
            for yi, (label, choice, key) in zip(y, rows):
                c = entry(choice, key)["schedules"][schedule]["claims"][name]
                if c["value"] is None:
                    continue
                color = VERDICT_COLORS.get(c["verdict"], "0.3")
                low, high = c["interval"]
                ax.plot([low, high], [yi, yi], color=color, lw=2.2)
                ax.plot([c["value"]], [yi], "o", color=color, ms=4)
            ax.axvline(THRESHOLDS[name], color="0.3", ls=":", lw=1)
            ax.set_yticks(y)
            ax.set_yticklabels([label for label, *_ in rows] if col == 0 else [], fontsize=7)
            ax.set_title(f"{schedule}: {name}", fontsize=9)
    panels = (("rep. 4 test miss", "Fig. 4.1: rep. 4 final test miss"),
              ("rep. 3 - rep. 4 test error", "Fig. 4.1: rep. 3 - rep. 4 final test error"))
    for col, (measure, title) in enumerate(panels):
        ax = axes[len(CLAIMS), col]
        for yi, (label, choice, key) in zip(y, rows):
            m = entry(choice, key)["fig_4_1"].get(measure)
            if m is None:  # nothing carries between trainings in the one §4.2 training
                ax.text(0.02, yi, "not applicable (one training)", fontsize=7, color="0.4",
                        va="center", transform=ax.get_yaxis_transform())
                continue
            low, high = m["interval"]
            ax.plot([low, high], [yi, yi], color=PALETTE[0], lw=2.2)
            ax.plot([m["value"]], [yi], "o", color=PALETTE[0], ms=4)
        if measure.startswith("rep. 3 -"):
            ax.axvline(0.0, color="0.3", ls=":", lw=1)
        ax.set_yticks(y)
        ax.set_yticklabels([label for label, *_ in rows] if col == 0 else [], fontsize=7)
        ax.set_title(title, fontsize=9)
    fig.suptitle(f"The report's network under the choices the report leaves open, one changed at "
                 f"a time ({record['config']['runs']} runs per setting and schedule)\nmeasure and "
                 f"95% interval, coloured by verdict: green reproduced, orange partly, red not "
                 f"reproduced, grey inconclusive; dotted: the claim's threshold", fontsize=10)
    save(fig, path)


# -- the claims ---------------------------------------------------------------------------

# what the choice's claim says it is against, in words
AGAINST = {
    "unit function": "tanh with -1/+1 targets (the package's) against the logistic sigmoid "
                     "with 0/1 and with 0.1/0.9 targets",
    "analog input scaling": "analog inputs in [0, 1] (the package's) against [-1, 1] and the "
                            "raw cell indices",
    "initial weights": "initial weights uniform in +-0.5 (the package's) against +-0.1 and +-1",
    "momentum between trainings": "the momentum term kept from one training to the next (the "
                                  "package's) against reset at each training",
}


RULE = ("rule: reproduced if no §4.3 verdict (four claims, two schedules) under any of the "
        "choice's settings differs from the package default's, not reproduced if one differs "
        "decisively (between two decided verdicts: reproduced, partly, not reproduced), "
        "inconclusive otherwise (a verdict moves only to or from inconclusive); each §4.3 "
        "verdict decided on its own 95% interval (sec_4_3_neural_dyna's rules)")


def does_not_depend_on(choice: str, table: dict) -> dict:
    """The claim of one choice: the §4.3 verdicts do not depend on it."""
    changes = []
    for value, label in CHOICES[choice][1][1:]:
        for schedule in SCHEDULES:
            got = table[choice][value][schedule]["claims"]
            for name in CLAIMS:
                if got[name]["differs from default"] != "same":
                    base = table[None][None][schedule]["claims"][name]
                    # the oblivious claim is "not reproduced" wherever the model after trial 1
                    # is no better than "the robot always moves": its wrong share says so
                    before = table[None][None][schedule]["model wrong after trial 1"]
                    after = table[choice][value][schedule]["model wrong after trial 1"]
                    wrong = "" if name != "oblivious" else (
                        f"; the model after trial 1 wrong on {_number(before['value'])} -> "
                        f"{_number(after['value'])} of the pairs")
                    changes.append((got[name]["differs from default"],
                                    f"{schedule}, {label}: {name} {base['verdict']} -> "
                                    f"{got[name]['verdict']} ({_number(base['value'])} -> "
                                    f"{_number(got[name]['value'])} "
                                    f"{_interval_text(got[name])}{wrong})"))
    decisive = [text for kind, text in changes if kind == "decisive"]
    undecided = [text for kind, text in changes if kind == "undecided"]
    verdict = (REPRODUCED if not changes else NOT_REPRODUCED if decisive else INCONCLUSIVE)
    n_compared = len(CHOICES[choice][1][1:]) * len(SCHEDULES) * len(CLAIMS)
    evidence = (f"of {n_compared} verdicts ({len(CHOICES[choice][1]) - 1} settings x "
                f"{len(SCHEDULES)} schedules x {len(CLAIMS)} claims) "
                f"{len(decisive)} differ decisively from the default's"
                + (": " + "; ".join(decisive) if decisive else "")
                + f", {len(undecided)} move to or from inconclusive"
                + (": " + "; ".join(undecided) if undecided else "")
                + f"; {RULE}")
    measure = intervals.exact(len(decisive), unit="verdicts that differ decisively",
                              why="a count of verdicts")
    return claim(f"(ours) The §4.3 verdicts of the report's network (rep. 4, 5 hidden, ETA 0.05, "
                 f"MOM 0.5), under both training schedules, do not depend on the {choice} "
                 f"({AGAINST[choice]}).", verdict, evidence, measure=measure, role="ours")


def _number(x) -> str:
    return "n/a" if x is None or not np.isfinite(x) else f"{x:.2f}"


def _interval_text(c: dict) -> str:
    return "" if c["interval"] is None else f"[{c['interval'][0]:.2f}, {c['interval'][1]:.2f}]"


EXPERIMENT = Experiment(
    name="network_choices", report_figure="§4.1-4.3 (choices)",
    title="The report's network under the choices the report leaves open", run=run, plot=plot,
    group="sensitivity", add_arguments=add_arguments, minutes=5.0, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
