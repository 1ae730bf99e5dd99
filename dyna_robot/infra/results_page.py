"""The results page, ``figures/README.md``, rendered from the experiments' JSON records alone.

``dyna-robot report`` (and ``dyna-robot reproduce`` at its end) writes it; a test renders
it again from the committed JSONs and fails if the committed page differs, so it cannot go
stale. Every number on it is read from a JSON of the folder: the experiments' records
(``<name>.json``: each claim's words, verdict, measure and evidence, the runtime) and the
benchmarks' (``verdict_stability.json``, ``bench_*.json``). Nothing else on it changes from
one machine to another: no date, no path, no host.

What is on it, in this order: the verdicts counted for the report's half and the robot's;
an index (the report's figure or section, the experiment, its verdict, the command that
regenerates it and the CPU-minutes it took); one section per experiment record, the
report's experiments in the report's order and then the robot's (``registry``): each claim
quoted with its verdict, its measure (value, 95% interval, n), its rule in one line and
its evidence, the figure, and the deviations that bear on it (``figures/DEVIATIONS.md``'s
last column); then the verdicts on held-out seeds and the speed benchmarks.

``render_readme_block`` is the one-screen table of the top-level ``README.md`` (between
its ``RESULTS_START`` and ``RESULTS_END`` markers), made from the same records.
"""

from __future__ import annotations

import functools
import json
import math
import os
import re
import textwrap
from pathlib import Path

from .experiment import FIGURES_DIR, REPO_ROOT, VERDICTS
from ..store.output import write_atomic

WIDTH = 100  # prose is wrapped at this many characters
MAX_CELL = 300  # no table cell is longer
LONG_EVIDENCE = 400  # an evidence string longer than this goes into a details block
README = REPO_ROOT / "README.md"
DEVIATIONS = FIGURES_DIR / "DEVIATIONS.md"
RESULTS_START = "<!-- results: written by `dyna-robot report` from figures/*.json; do not edit -->"
RESULTS_END = "<!-- end of results -->"
# in the order of the page: the registry's order (``registry.ORDER``) puts report §6's
# future work right after the report's own experiments
GROUPS = {"report": "The report's experiments",
          "future": "The future-work experiments",
          "robot": "The robot experiments", "sensitivity": "The sensitivity experiments",
          "other": "Other records"}
EVERY = {"report": "every report experiment", "robot": "every robot experiment",
         "sensitivity": "every sensitivity experiment",
         "future": "every future-work experiment"}
KEEP = "\x1f"  # a space that ``wrap`` does not break at
ROLE_WORDS = {"sanity check": "sanity check, not counted in the verdict",
              "structural check": "structural check, not counted in the verdict",
              "ours": "ours: a setting the report never ran, not counted in the verdict"}


# -- reading ---------------------------------------------------------------------------------

def load_records(folder: Path) -> tuple[dict[str, dict], dict[str, dict]]:
    """The folder's experiment records ({name: record}, those with ``claims``) and its
    other JSONs ({file stem: content}: the benchmarks), each in file-name order."""
    records, others = {}, {}
    for path in sorted(Path(folder).glob("*.json")):
        data = json.loads(path.read_text())
        if isinstance(data, dict) and "claims" in data:
            records[data.get("name", path.stem)] = data
        else:
            others[path.stem] = data
    return records, others


@functools.lru_cache(maxsize=1)
def _registered() -> tuple[tuple[str, str], ...]:
    from .registry import all_experiments  # the scripts import torch: only when asked

    return tuple((e.name, "pending" if e.full_run_pending else e.group) for e in all_experiments())


def experiment_order() -> list[tuple[str, str]]:
    """(name, group) of every registered experiment, in the order ``dyna-robot list`` and
    ``reproduce`` use (the report's figure order, then the robot's); a group is "pending"
    while the experiment's full-scale run has not been made."""
    return list(_registered())


def load_deviations(path: Path = DEVIATIONS) -> list[dict]:
    """The deviations table's rows: {"name", "anchor", "bears_on": [names] or a group}."""
    if not Path(path).exists():
        return []
    rows = []
    for line in Path(path).read_text().splitlines():
        m = re.match(r'\|\s*<a name="([^"]+)"></a>(.*)', line)
        if not m:
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
        name = re.sub(r"<a [^>]*></a>", "", cells[0]).strip()
        last = cells[-1]
        group = next((g for g, words in EVERY.items() if last == words), None)
        rows.append({"name": name, "anchor": m.group(1),
                     "bears_on": group if group else re.findall(r"`([^`]+)`", last)})
    return rows


# -- formatting ------------------------------------------------------------------------------

def number(x, digits: int | None = None) -> str:
    """A measured number as the page prints it: integers as integers, else 2 decimals (3
    significant digits below 0.1), the sign of a negative kept."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    if isinstance(x, bool):
        return str(x)
    if float(x).is_integer() and abs(x) < 1e9 and digits is None:
        return f"{int(x)}"
    if digits is None:
        digits = 2 if abs(x) >= 0.1 or x == 0 else max(2, 2 - int(math.floor(math.log10(abs(x)))))
    return f"{x:.{digits}f}"


def interval_digits(value, interval) -> int:
    """One number of decimals for a value and its interval: 1 where all are 100 or more,
    2 down to 0.1, finer below (the finer of what each needs)."""
    finite = [abs(v) for v in (value, *interval) if v is not None and v != 0 and math.isfinite(v)]
    smallest = min(finite) if finite else 1.0
    if smallest >= 100:
        return 1
    return 2 if smallest >= 0.1 else min(4, 2 - int(math.floor(math.log10(smallest))))


def minutes(cpu_s) -> str:
    if cpu_s is None:
        return "—"
    m = cpu_s / 60
    if m < 0.1:
        return "< 0.1"
    return f"{m:.1f}" if m < 100 else f"{m:.0f}"


def _escape_starts(lines: list[str]) -> list[str]:
    """A wrapped line must not begin what Markdown reads as a list, quote, heading or
    table: its first character is escaped."""
    out = []
    for i, line in enumerate(lines):
        if i and re.match(r"([-+*>#]|\d+[.)])(\s|$)", line):
            m = re.match(r"\d+", line)
            line = line[:m.end()] + "\\" + line[m.end():] if m else "\\" + line
        out.append(line)
    return out


def clean(text: str) -> str:
    """Prose from a JSON, safe in Markdown: one line, no raw HTML."""
    text = " ".join(str(text).split())
    return re.sub(r"<(?=[A-Za-z/!?])", "&lt;", text)


def wrap(text: str, first: str = "", rest: str | None = None, width: int = WIDTH) -> list[str]:
    """``text`` as lines of at most ``width`` characters, the first after ``first``, the
    others after ``rest`` (``first`` by default)."""
    rest = first if rest is None else rest
    # a link's text and a code span are not broken across lines
    kept = re.sub(r"\[[^\]]*\]\([^)]*\)|`[^`]*`", lambda m: m.group(0).replace(" ", KEEP),
                  clean(text))
    lines = textwrap.wrap(kept, width=width - 1, initial_indent=first, subsequent_indent=rest,
                          break_long_words=False, break_on_hyphens=False)
    if not lines:
        return [first.rstrip()]
    body = _escape_starts([lines[0][len(first):]] + [line[len(rest):] for line in lines[1:]])
    lines = [first + body[0]] + [rest + line for line in body[1:]]
    return [line.replace(KEEP, " ") for line in lines]


def cell(text: str, limit: int = MAX_CELL) -> str:
    """A table cell: one line, pipes escaped, at most ``limit`` characters."""
    text = clean(text).replace("|", "\\|")
    if len(text) > limit:
        text = text[:limit - 1].rsplit(" ", 1)[0].rstrip(",;:") + "…"
    return text


def table(header: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(cell(c) for c in row) + " |" for row in rows]
    return out


def anchor(name: str) -> str:
    """The anchor GitHub gives the heading ``### name`` of an experiment's section."""
    return re.sub(r"[^\w\- ]", "", name.lower()).replace(" ", "-")


# -- one claim, one experiment ----------------------------------------------------------------

def split_evidence(c: dict) -> tuple[str, str | None]:
    """A claim's evidence as (the measured numbers in words, the rule's sentence or None):
    ``rules.claim_by_rule`` writes "<prose>; measured <measure>; rule: <sentence>[; about N
    runs would decide it ...]"; the measure and the runs to decide are shown from the
    claim's own fields, so they are cut from the prose."""
    evidence = " ".join(str(c.get("evidence", "")).split())
    rule = None
    at = evidence.rfind("; rule: ")
    if at < 0 and evidence.startswith("rule: "):
        at = -2
    if at != -1:
        rule = evidence[at + 2 + len("rule: "):]
        evidence = evidence[:max(at, 0)]
        rule = re.sub(r"; (about \d+ runs would decide|no number of runs decides) it at the observed "
                      r"effect$", "", rule)
    m = re.search(r"; measured [^;]*$", evidence)
    if m and "value" in c:
        evidence = evidence[:m.start()]
    return evidence.strip(), rule


def describe_measure(c: dict) -> str | None:
    """"1.07 [0.95, 1.20] first trial / random walk, n = 210 (bootstrap 95% interval)"."""
    if "value" not in c:
        return None
    measure = c.get("measure", {})
    method, unit = measure.get("method", ""), measure.get("unit", "")
    value, (low, high), n = c["value"], c["interval"], c["n"]
    if method.startswith("exact"):
        return f"{number(value)} {unit}, {method}".replace("  ", " ")
    d = interval_digits(value, (low, high))
    text = f"{number(value, d)} [{number(low, d)}, {number(high, d)}] {unit}, n = {n}"
    if "k" in measure:
        text += f" ({measure['k']} of {n}; {method} 95% interval)"
    else:
        text += f" ({method} 95% interval)"
    if "higher" in measure and "lower" in measure:
        which = "paired seeds" if method.startswith("paired") else "pairs of runs"
        text += (f"; higher in {number(100 * measure['higher'], 0)}%, lower in "
                 f"{number(100 * measure['lower'], 0)}% of the {which}")
    return text


def choice_dependence(c: dict, sensitivity: dict | None) -> list[tuple[str, str]]:
    """What a network claim's verdict rests on beyond the report's words: the package's
    settings of the choices the report leaves open (``unreported_choices``), and, where the
    sensitivity record (``network_choices.json``) measured the claim (``claim_key``), the
    settings under which its verdict differs."""
    choices = c.get("unreported_choices")
    if not choices:
        return []
    items = [("Rests on", "choices the report leaves open, at the package's settings: "
              + "; ".join(f"{name}: {value}" for name, value in choices.items()))]
    not_rerun = (items[0][0], items[0][1] + " ([network_choices](#network_choices) measures the "
                 "§4.3 claims of the report's network and the Fig. 4.1 fit under the other "
                 "settings; this claim's own rule is not rerun there)")
    key = c.get("claim_key")
    if not sensitivity or key is None:
        return [not_rerun]
    schedule = next((name for name, label in sensitivity.get("schedules", {}).items()
                     if c["claim"].startswith(f"{label}:")), None)
    if schedule is None:  # another network's claim (the contrast network's)
        return [not_rerun]
    base, changes = None, []
    for choice, entry in sensitivity.get("choices", {}).items():
        for setting in entry.get("settings", {}).values():
            got = setting["schedules"][schedule]["claims"][key]
            if setting.get("default"):
                base, n = got["verdict"], got.get("n")
            elif got.get("differs from default", "same") != "same":
                changes.append(f"the {choice}: **{got['verdict']}** with {setting['label']}"
                               + (" (to or from inconclusive)"
                                  if got["differs from default"] == "undecided" else ""))
    if base is None:
        return items
    where = f"[network_choices](#{anchor('network_choices')})' own runs, {n} per setting"
    n_choices = len(sensitivity.get("choices", {}))
    items.append(("Depends on", (f"{'; '.join(changes)} -- against {base} at the package's "
                                 f"settings ({where})") if changes else
                  f"none of the {n_choices} choices: {base} under every setting ({where})"))
    return items


def render_claim(i: int, c: dict, sensitivity: dict | None = None) -> list[str]:
    role = c.get("role")
    head = f"**Claim {i}**" + (f" ({ROLE_WORDS.get(role, role)})" if role else "")
    out = [f"{head}: **{c['verdict']}**", ""]
    out += wrap(c["claim"], "> ")
    out.append("")
    prose, rule = split_evidence(c)
    measured = describe_measure(c)
    items = choice_dependence(c, sensitivity)
    if measured:
        items.append(("Measured", measured))
    if c.get("runs_to_decide") is not None:
        items.append(("Runs to decide", f"about {c['runs_to_decide']} at the observed effect"))
    if rule:
        items.append(("Rule", rule))
    short = prose and not measured and len(prose) <= LONG_EVIDENCE
    if short:  # no structured measure: the evidence is the numbers
        items.append(("Evidence", prose))
    for label, text in items:
        out += wrap(f"**{label}:** {text}", "- ", "  ")
    if items:
        out.append("")
    if prose and not short:
        summary = "Evidence" if measured else "Evidence: the measured numbers"
        out += [f"<details><summary>{summary}</summary>", ""] + wrap(prose) + ["", "</details>", ""]
    return out


def cpu_seconds(name: str, record: dict, others: dict) -> tuple[float | None, str]:
    """The CPU time an experiment took, and where it is read: its runs' own records where
    ``bench_robot_group.json`` counted them (a robot record is assembled from run folders,
    so its ``runtime`` holds only the assembly), else the record's ``runtime``."""
    for row in (others.get("bench_robot_group") or {}).get("experiments", []):
        if row.get("name") == name and row.get("runs"):
            return row.get("cpu_seconds"), f"its {row['runs']} runs (`bench_robot_group.json`)"
    return (record.get("runtime") or {}).get("cpu_s"), "the JSON's `runtime`"


def render_experiment(name: str, record: dict, others: dict, deviations: list[dict],
                      folder: Path, sensitivity: dict | None = None) -> list[str]:
    cpu, source = cpu_seconds(name, record, others)
    out = [f"### {name}", ""]
    facts = (f"**{record.get('report_figure', '—')}** · {record.get('title', '')} · verdict "
             f"**{record['verdict']}** · seed {record.get('seed', '—')}"
             + (" · a `--quick` run, not the full-scale result" if record.get("quick") else "")
             + f" · {minutes(cpu)} CPU-minutes ({source}) · regenerate: "
             f"`dyna-robot figure {name}` "
             f"([script]({_relative(REPO_ROOT / 'experiments', folder)}/{name}.py))")
    out += wrap(facts) + [""]
    if (Path(folder) / f"{name}.png").exists():
        out += [f"![{name}]({name}.png)", ""]
    bearing = [d for d in deviations if isinstance(d["bears_on"], list) and name in d["bears_on"]]
    if bearing:
        links = ", ".join(f"[{d['name']}]({_deviations_link(folder)}#{d['anchor']})" for d in bearing)
        out += wrap(f"Deviations that bear on it: {links}.") + [""]
    for i, c in enumerate(record["claims"], 1):
        out += render_claim(i, c, sensitivity)
    return out


def _relative(path: Path, folder: Path) -> str:
    """``path`` as a link from a page in ``folder``."""
    return Path(os.path.relpath(Path(path).resolve(), Path(folder).resolve())).as_posix()


def _deviations_link(folder: Path) -> str:
    return _relative(DEVIATIONS, folder)


# -- the summary, the index, the benchmarks ---------------------------------------------------

def counts(verdicts: list[str]) -> list[str]:
    return [str(sum(v == w for v in verdicts)) for w in VERDICTS]


def verdict_summary(halves: dict[str, list[tuple[str, dict]]]) -> list[str]:
    rows = []
    for group, items in halves.items():
        if not items:
            continue
        words = GROUPS[group].lower().replace("the ", "", 1)
        records = [r for _, r in items]
        overall = [r["verdict"] for r in records]
        rows.append([f"{words}: experiments", str(len(records))] + counts(overall))
        claims = [c for r in records for c in r["claims"]]
        counted = [c["verdict"] for c in claims if c.get("role") is None]
        rows.append([f"{words}: claims counted", str(len(counted))] + counts(counted))
        aside = [c["verdict"] for c in claims if c.get("role") is not None]
        if aside:
            rows.append([f"{words}: claims not counted (ours, checks)", str(len(aside))] + counts(aside))
    return table(["", "n", *VERDICTS], rows)


def index(halves, others) -> list[str]:
    rows = []
    for items in halves.values():
        for name, r in items:
            cpu, _ = cpu_seconds(name, r, others)
            rows.append([r.get("report_figure", "—"), f"[{name}](#{anchor(name)})", r["verdict"],
                         f"`dyna-robot figure {name}`", minutes(cpu)])
    return table(["report", "experiment", "verdict", "regenerate", "CPU min"], rows)


def render_stability(s: dict) -> list[str]:
    seeds = s.get("seeds", [])
    out = ["## Verdicts on held-out seeds", ""]
    flips = s.get("unexcused") or []
    text = (f"`python experiments/bench/verdict_stability.py` runs the report's experiments again at "
            f"master seeds {', '.join(str(x) for x in seeds)} (`verdict_stability.json`): "
            f"{s.get('n_stable')} of {s.get('n_claims')} claims give the same verdict on every seed "
            f"({number(100 * s.get('stable_share', 0), 0)}%; {s.get('n_report_stable')} of the "
            f"{s.get('n_report_claims')} claims about the report), against a goal of "
            f"{number(100 * s.get('goal', 0), 0)}%: {'met' if s.get('met') else 'not met'}. "
            + ("No claim flips between two decided verdicts: each that differs is inconclusive on "
               "at least one seed." if not flips else
               f"Claims that flip between two decided verdicts: {', '.join(flips)}."))
    out += wrap(text) + [""]
    rows = [[f"[{r['experiment']}](#{anchor(r['experiment'])})",
             cell(f"{r['index'] + 1}. {r['claim']}", 150),
             " / ".join(r["verdicts"].get(str(x), "—") for x in seeds)]
            for r in s.get("rows", []) if not r.get("stable")]
    if rows:
        out += table(["experiment", "claim", "seeds " + " / ".join(str(x) for x in seeds)], rows) + [""]
    moved = {k: v for k, v in (s.get("overall_verdicts") or {}).items() if len(set(v.values())) > 1}
    if moved:
        out += table(["experiment", "overall verdict, seeds " + " / ".join(str(x) for x in seeds)],
                     [[f"[{k}](#{anchor(k)})", " / ".join(v.get(str(x), "—") for x in seeds)]
                      for k, v in moved.items()]) + [""]
    return out


def render_speed(others: dict) -> list[str]:
    out = ["## Speed", ""]
    b = others.get("bench_reproduce")
    if b:
        met = "met" if b.get("met") else "missed"
        base = b.get("baseline")
        if base and "scaled_cpu_s" in base:
            said = (f"{number(b.get('total_cpu_s'), 0)} CPU-s together, and commit {base['rev']}'s "
                    f"report group, run at the same time in a second process, "
                    f"{number(base['total_cpu_s'], 0)} CPU-s: a ratio of {base['ratio']:.3f}. This "
                    f"machine's speed drifts, so the target is read on the baseline's recorded idle "
                    f"cost ({number(base['idle_cpu_s'], 0)} CPU-s): ours at that speed "
                    f"{number(base['scaled_cpu_s'], 0)} CPU-s against a target of "
                    f"{number(b.get('target_cpu_s'), 0)}: {met}.")
        else:
            said = (f"{number(b.get('total_cpu_s'), 0)} CPU-s together against a target of "
                    f"{number(b.get('target_cpu_s'), 0)}: {met}.")
        out += wrap(f"`python experiments/bench/bench_reproduce.py` (`bench_reproduce.json`): every "
                    f"report experiment at full scale, one after another, each as a user runs it: "
                    + said) + [""]
        out += table(["experiment", "CPU-s"], [[k, number(v, 1)] for k, v in b.get("cpu_s", {}).items()])
        out.append("")
    g = others.get("bench_robot_group")
    if g:
        out += wrap(f"`python experiments/bench/bench_robot_group.py` (`bench_robot_group.json`): "
                    f"the robot experiments' committed full-scale runs, "
                    f"{number(g.get('total_cpu_seconds', 0) / 3600, 1)} CPU-hours and "
                    f"{number(g.get('total_seconds', 0) / 3600, 1)} hours of run time together; "
                    f"with `--jobs 2` about {number(g.get('wall_hours_jobs_2'), 1)} hours (at least "
                    f"{number(g.get('wall_hours_jobs_2_at_least'), 1)}).") + [""]
        out += table(["experiment", "runs", "CPU-hours", "hours", "counted from"],
                     [[r.get("name", ""), str(r.get("runs", 0)), number(r.get("cpu_seconds", 0) / 3600, 2),
                       number(r.get("seconds", 0) / 3600, 2), r.get("from", "")]
                      for r in g.get("experiments", [])])
        out.append("")
    c = others.get("bench_cyclic_training")
    if c:
        per = c.get("per_cycle_s") or {}
        out += wrap(f"`python experiments/bench/bench_cyclic_training.py` "
                    f"(`bench_cyclic_training.json`): §4's cyclic training of a two-layer network, "
                    f"{c.get('lanes')} lanes x {c.get('tuples')} stored tuples, "
                    f"{number(1000 * per.get('generic', float('nan')), 2)} ms per cycle with the "
                    f"generic kernel, {number(1000 * per.get('two_layers', float('nan')), 2)} ms with "
                    f"the written-out one ({number(c.get('ratio'), 2)}x); the same bits: "
                    f"{'yes' if c.get('bit_identical') else 'no'}.") + [""]
    m = others.get("bench_mbpo")
    if m:
        out += wrap(f"`python experiments/bench/bench_mbpo.py` (`bench_mbpo.json`, one torch thread): "
                    f"CPU-s per real step, target for MBPO {number(m.get('target_cpu_s_per_step'))}: "
                    f"{m.get('verdict', '')}.") + [""]
        out += table(["agent", "CPU-s per real step", "steps timed"],
                     [[r.get("label", ""), number(r.get("cpu_s_per_step"), 3), str(r.get("steps", ""))]
                      for r in m.get("results", [])])
        out.append("")
    p = others.get("bench_mpc")
    if p:
        ev = p.get("evaluation") or {}
        out += wrap(f"`python experiments/bench/bench_mpc.py` (`bench_mpc.json`, one thread, a "
                    f"{p.get('model_layers')} x {p.get('model_hidden')} world model): milliseconds per "
                    f"planning step, target {number(p.get('target_ms'))} ms: {p.get('verdict', '')}"
                    + (f"; an evaluation's {ev.get('trials')} trials planned side by side cost "
                       f"{number(ev.get('side_by_side_ms_per_trial_step'), 1)} ms per trial-step "
                       f"against {number(ev.get('one_by_one_ms_per_trial_step'), 1)} one by one "
                       f"({number(ev.get('speed_up'), 2)}x)" if ev else "") + ".") + [""]
        horizons = sorted({r.get("horizon") for r in p.get("rows", [])})
        grid: dict[tuple, dict] = {}
        for r in p.get("rows", []):
            grid.setdefault((r.get("planner"), r.get("candidates"), r.get("iterations")), {})[
                r.get("horizon")] = r.get("ms")
        out += table(["planner", "candidates", "iterations", *(f"ms, horizon {h}" for h in horizons)],
                     [[str(k[0]), str(k[1]), str(k[2]), *(number(v.get(h), 1) for h in horizons)]
                      for k, v in grid.items()])
        out.append("")
    d = others.get("bench_dreamer")
    if d:
        out += wrap(f"`python experiments/bench/bench_dreamer.py` (`bench_dreamer.json`, device "
                    f"{d.get('device')}, {d.get('threads')} thread): seconds per update.") + [""]
        out += table(["configuration", "CPU-s per update", "parameters"],
                     [[k, number(v.get("cpu_s_per_update"), 2), str(v.get("parameters", ""))]
                      for k, v in (d.get("results") or {}).items()])
        out.append("")
    w = others.get("bench_sweep")
    if w:
        out += wrap(f"`python experiments/bench/bench_sweep.py` (`bench_sweep.json`): {w.get('runs')} "
                    f"CPU-bound runs in {number(w.get('seconds_jobs_1'))} s with `--jobs 1` and "
                    f"{number(w.get('seconds_jobs_2'))} s with `--jobs 2`, a "
                    f"{number(w.get('speedup'), 2)}x speed-up against a target of "
                    f"{number(w.get('target'), 1)}x: {'met' if w.get('met') else 'missed'}; the same "
                    f"numbers either way: {'yes' if w.get('same_numbers') else 'no'}.") + [""]
    return out if len(out) > 2 else []


# -- the page ---------------------------------------------------------------------------------

def halves_of(records: dict[str, dict], order: list[tuple[str, str]]) -> dict[str, list]:
    halves: dict[str, list] = {g: [] for g in GROUPS}
    known = set()
    for name, group in order:
        known.add(name)
        if name in records and group != "pending":
            halves[group if group in GROUPS else "other"].append((name, records[name]))
    halves["other"] += [(n, r) for n, r in records.items() if n not in known]
    return halves


def render(folder: Path = FIGURES_DIR, order: list[tuple[str, str]] | None = None,
           deviations: list[dict] | None = None) -> str:
    """The results page of ``folder`` (its ``README.md``), from its JSON files."""
    folder = Path(folder)
    records, others = load_records(folder)
    order = experiment_order() if order is None else order
    deviations = load_deviations() if deviations is None else deviations
    halves = halves_of(records, order)
    link = _deviations_link(folder)
    out = ["# Results: the report's claims against the package's numbers", ""]
    out += wrap("Written by `dyna-robot report` from the JSON records in this folder (and "
                "`dyna-robot reproduce` rewrites it at its end): every number here is read from "
                "one of them. How a verdict is decided: "
                f"[the README]({_relative(README, folder)}#how-a-verdict-is-decided). The "
                f"deviations from the report: [DEVIATIONS.md]({link}).") + [""]
    out += ["## Verdicts", ""] + verdict_summary(halves) + [""]
    out += ["## Index", ""] + index(halves, others) + [""]
    for group, items in halves.items():
        if not items:
            continue
        out += [f"## {GROUPS[group]}", ""]
        common = [d for d in deviations if d["bears_on"] == group]
        if common:
            links = ", ".join(f"[{d['name']}]({link}#{d['anchor']})" for d in common)
            out += wrap(f"Deviations that bear on {EVERY[group]}: {links}.") + [""]
        for name, record in items:
            out += render_experiment(name, record, others, deviations, folder,
                                     (records.get("network_choices") or {}).get("sensitivity"))
    if "verdict_stability" in others:
        out += render_stability(others["verdict_stability"])
    out += render_speed(others)
    while out and out[-1] == "":
        out.pop()
    return "\n".join(out) + "\n"


def render_readme_block(folder: Path = FIGURES_DIR, order: list[tuple[str, str]] | None = None) -> str:
    """The README's one-screen table of every experiment and its verdict, between the
    markers, linking to each experiment's section of the results page."""
    records, others = load_records(folder)
    order = experiment_order() if order is None else order
    halves = halves_of(records, order)
    lines = [RESULTS_START, ""]
    b, g = others.get("bench_reproduce"), others.get("bench_robot_group")
    said = []
    if b:
        base = b.get("baseline") or {}
        cost = (f"about {minutes(base['scaled_cpu_s'])} CPU-minutes on an idle machine "
                f"({minutes(b.get('total_cpu_s'))} measured beside a baseline on a busy one)"
                if "scaled_cpu_s" in base else f"{minutes(b.get('total_cpu_s'))} CPU-minutes")
        said.append(f"`dyna-robot reproduce` takes {cost} (`figures/bench_reproduce.json`)")
    if g:
        said.append(f"the robot experiments' runs {number(g.get('total_cpu_seconds', 0) / 3600, 1)} "
                    f"CPU-hours (`figures/bench_robot_group.json`)")
    summary = []
    for group, items in halves.items():
        if items:
            verdicts = [r["verdict"] for _, r in items]
            summary.append(f"{GROUPS[group].lower().replace('the ', '', 1)}, {len(items)}: "
                           + ", ".join(f"{n} {w}" for w, n in zip(VERDICTS, counts(verdicts)) if n != "0"))
    text = ("Verdicts (" + "; ".join(summary) + ")." if summary else "")
    if said:
        text += " Measured: " + "; ".join(said) + "."
    lines += wrap(text) + [""]
    rows = []
    for name, group in order:
        figure = records[name].get("report_figure", "—") if name in records else "—"
        where = f"[{name}](figures/README.md#{anchor(name)})" if name in records else name
        files = f"[script](experiments/{name}.py), [png](figures/{name}.png)"
        if name in records and group != "pending":
            cpu, _ = cpu_seconds(name, records[name], others)
            rows.append([figure, f"{where} ({files})", minutes(cpu), records[name]["verdict"]])
        else:
            rows.append([figure, f"{name} ([script](experiments/{name}.py))", "—",
                         "not yet run at full scale"])
    lines += table(["report", "experiment", "CPU min", "verdict"], rows)
    lines += ["", RESULTS_END]
    return "\n".join(lines)


def with_readme_block(readme_text: str, block: str) -> str:
    """``readme_text`` with its results block replaced by ``block``."""
    start, end = readme_text.find(RESULTS_START), readme_text.find(RESULTS_END)
    if start < 0 or end < start:
        raise ValueError(f"README.md has no results block ({RESULTS_START!r} ... {RESULTS_END!r})")
    return readme_text[:start] + block + readme_text[end + len(RESULTS_END):]


def expected(folder: Path = FIGURES_DIR, readme: Path | None = README) -> dict[Path, str]:
    """What ``write`` writes: {path: text} for ``folder/README.md`` and, where ``folder`` is
    the committed figures/ and the README has its results block, the README."""
    folder = Path(folder).resolve()
    order = experiment_order()
    out = {folder / "README.md": render(folder, order)}
    if readme is not None and folder == FIGURES_DIR.resolve() and Path(readme).exists():
        text = Path(readme).read_text()
        if RESULTS_START in text:
            out[Path(readme)] = with_readme_block(text, render_readme_block(folder, order))
    return out


def stale(folder: Path = FIGURES_DIR, readme: Path | None = README) -> list[Path]:
    """The files ``write`` would change."""
    return [p for p, text in expected(folder, readme).items()
            if not p.exists() or p.read_text() != text]


def write(folder: Path = FIGURES_DIR, readme: Path | None = README) -> list[Path]:
    """Write ``folder/README.md``, and, for the committed figures, the README's results
    block; returns the files whose text changed."""
    changed = []
    for path, text in expected(folder, readme).items():
        if not path.exists() or path.read_text() != text:
            write_atomic(path, text)
            changed.append(path)
    return changed
