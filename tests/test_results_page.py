"""The results page (figures/README.md) and the README's table of experiments are what
`dyna-robot report` writes from the committed JSONs, byte for byte; the page has a section
per record, every number on it read from a JSON; the README serves its four uses."""

import json
import re
import shutil

import pytest

from dyna_robot.infra import cli, results_page
from dyna_robot.infra.experiment import FIGURES_DIR, REPO_ROOT
from dyna_robot.stats.intervals import share
from dyna_robot.infra.registry import all_experiments
from dyna_robot.infra.rules import Rule, above, claim_by_rule

README = REPO_ROOT / "README.md"
PAGE = FIGURES_DIR / "README.md"


def committed_records() -> dict:
    return results_page.load_records(FIGURES_DIR)[0]


def test_the_committed_page_and_readme_table_are_what_report_writes_from_the_jsons():
    stale = results_page.stale(FIGURES_DIR, README)
    assert not stale, (f"{[str(p) for p in stale]} differ from what the committed JSONs give: "
                       "run `dyna-robot report` and commit the result")


def test_report_check_says_whether_the_page_is_up_to_date(tmp_path, capsys):
    assert cli.main(["report", "--check"]) == 0
    for path in FIGURES_DIR.glob("fig_2_world.*"):
        shutil.copy(path, tmp_path / path.name)
    assert cli.main(["report", "--folder", str(tmp_path), "--check"]) == 1  # no page yet
    assert cli.main(["report", "--folder", str(tmp_path)]) == 0
    assert cli.main(["report", "--folder", str(tmp_path), "--check"]) == 0
    assert f"wrote {tmp_path / 'README.md'}" in capsys.readouterr().out


def test_one_section_per_committed_record_with_its_verdict_and_each_claims():
    page = PAGE.read_text()
    sections = dict(re.findall(r"^### (\S+)\n\n(.*?)(?=^### |^## |\Z)", page, re.M | re.S))
    for name, record in committed_records().items():
        assert name in sections, f"figures/README.md has no section for {name}"
        text = sections[name]
        assert f"verdict **{record['verdict']}**" in " ".join(text.split())
        for i, c in enumerate(record["claims"], 1):
            assert re.search(rf"^\*\*Claim {i}\*\*.*: \*\*{re.escape(c['verdict'])}\*\*$", text, re.M), (name, i)
        if (FIGURES_DIR / f"{name}.png").exists():
            assert f"![{name}]({name}.png)" in text


def test_the_page_follows_the_report_order_then_the_robots():
    page = PAGE.read_text()
    at = {name: page.index(f"\n### {name}\n") for name in committed_records()}
    order = [e.name for e in all_experiments() if e.name in at]
    assert sorted(at, key=at.get) == order
    report = [e.name for e in all_experiments() if e.group == "report" and e.name in at]
    robot = [e.name for e in all_experiments() if e.group == "robot" and e.name in at]
    assert max(at[n] for n in report) < page.index("\n## The robot experiments\n") < min(at[n] for n in robot)


def test_verdicts_are_counted_for_each_half():
    page = PAGE.read_text()
    records = committed_records()
    groups = {e.name: e.group for e in all_experiments()}
    for group, words in (("report", "report's experiments"), ("robot", "robot experiments")):
        verdicts = [r["verdict"] for n, r in records.items() if groups.get(n) == group]
        row = next(line for line in page.splitlines() if line.startswith(f"| {words}: experiments |"))
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[1] == str(len(verdicts))
        assert cells[2:] == [str(verdicts.count(v)) for v in results_page.VERDICTS]


def lines_of(path):
    return path.read_text().splitlines()


@pytest.mark.parametrize("path", [README, PAGE], ids=["README.md", "figures/README.md"])
def test_prose_wraps_at_100_characters_and_no_table_cell_runs_past_300(path):
    in_code = False
    for i, line in enumerate(lines_of(path), 1):
        in_code ^= line.startswith("```")
        if line.startswith("|"):
            cells = re.split(r"(?<!\\)\|", line.strip().strip("|"))
            assert max(len(c.strip()) for c in cells) <= results_page.MAX_CELL, (path.name, i)
        elif not in_code or path == README:
            assert len(line) <= results_page.WIDTH, (path.name, i, line)


def test_the_readme_is_short_and_shows_the_four_uses_first():
    lines = lines_of(README)
    # a newcomer's page: the client section (outside agents, load/play, time limits) took it
    # from 290 lines to about 350; past 360 the detail belongs in a docstring or the results
    assert len(lines) <= 360
    first = "\n".join(lines[:100])
    for command in ("dyna-robot figure", "dyna-robot reproduce", "dyna-robot compare"):
        assert command in first, command
    for heading in ("### 1. Regenerate a figure", "### 2. Run one script",
                    "### 3. Compare table and network", "### 4. Read the code",
                    "## How a verdict is decided", "## Glossary"):
        assert heading in lines, heading
    assert "## Status" not in lines  # the changelog is the git log


def test_every_number_on_the_page_changes_with_its_json(tmp_path):
    """The page is rendered from the records: a claim's value, a runtime and a benchmark's
    total, changed in a copy of the JSONs, change on the page; nothing is typed in."""
    for path in FIGURES_DIR.glob("*.json"):
        shutil.copy(path, tmp_path / path.name)
    order = results_page.experiment_order()
    before = results_page.render(tmp_path, order)
    record = json.loads((tmp_path / "fig_3_lookup_table.json").read_text())
    record["claims"][1]["value"], record["claims"][1]["interval"] = 12.3456, [10.0, 15.0]
    record["runtime"]["cpu_s"] = 4321.0
    (tmp_path / "fig_3_lookup_table.json").write_text(json.dumps(record))
    bench = json.loads((tmp_path / "bench_reproduce.json").read_text())
    bench["total_cpu_s"] = 98765.0
    (tmp_path / "bench_reproduce.json").write_text(json.dumps(bench))
    after = results_page.render(tmp_path, order)
    assert "12.35 [10.00, 15.00] steps" in after and "12.35 [10.00" not in before
    assert "72.0 CPU-minutes" in after and "98765 CPU-s" in after
    assert results_page.render(tmp_path, order) == after  # deterministic


def test_a_claim_by_rule_renders_its_measure_rule_and_evidence_apart():
    rule = Rule(reproduced=above("hits", 0.5, "more than half of the runs hit"))
    c = claim_by_rule("Most runs hit.", rule, {"hits": share(7, 10)}, "7 of 10 runs hit")
    prose, sentence = results_page.split_evidence(c)
    assert prose == "7 of 10 runs hit"
    assert sentence.startswith("reproduced if more than half of the runs hit")
    text = "\n".join(results_page.render_claim(1, c))
    assert "0.70 [0.40, 0.89] share of runs, n = 10 (7 of 10; Wilson 95% interval)" in " ".join(text.split())
    assert "> Most runs hit." in text and "**Rule:**" in text and "<summary>Evidence</summary>" in text
    assert "**Runs to decide:**" in "\n".join(results_page.render_claim(1, {**c, "runs_to_decide": 12}))


def test_wrapped_prose_starts_no_markdown_list_quote_or_heading():
    lines = results_page.wrap("a " * 48 + "- b " + "c " * 45 + "1. d " + "e " * 45 + "# f")
    assert all(len(line) <= results_page.WIDTH for line in lines)
    assert not any(re.match(r"([-+*>#]|\d+[.)])\s", line) for line in lines[1:])
    assert " ".join(lines).replace("\\", "") == " ".join(("a " * 48 + "- b " + "c " * 45 + "1. d "
                                                           + "e " * 45 + "# f").split())


def test_every_deviation_bears_on_experiments_that_exist_and_is_linked_from_the_page():
    names = {e.name for e in all_experiments()}
    deviations = results_page.load_deviations()
    assert deviations and len({d["anchor"] for d in deviations}) == len(deviations)
    page = PAGE.read_text()
    for d in deviations:
        bears = d["bears_on"]
        assert bears in ("report", "robot") or (bears and set(bears) <= names), (d["name"], bears)
        assert f"(DEVIATIONS.md#{d['anchor']})" in page, d["name"]


def test_the_speed_section_shows_the_cyclic_training_benchmark():
    from dyna_robot.infra.results_page import render_speed

    bench = {"lanes": 50, "tuples": 1000, "ratio": 1.66, "bit_identical": True,
             "per_cycle_s": {"generic": 0.00995, "two_layers": 0.006}}
    text = " ".join(render_speed({"bench_cyclic_training": bench}))
    assert "9.95 ms" in text and "1.66x" in text and "the same bits: yes" in text
    assert "bench_cyclic_training" not in " ".join(render_speed({}))
