"""How the experiment scripts are written: a variant shares code with its base through a
library module (not by loading the base script), and each script reads top to bottom as
docstring, settings, ``run``, ``plot``, claims."""

import ast

from dyna_robot.infra.registry import EXPERIMENTS_DIR

SCRIPTS = sorted(EXPERIMENTS_DIR.glob("*.py"))


def _names_used(tree: ast.AST) -> set[str]:
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            names.add(node.id)
        elif isinstance(node, ast.Attribute):
            names.add(node.attr)
        elif isinstance(node, ast.ImportFrom):
            names.update(alias.name for alias in node.names)
    return names


def test_no_experiment_script_loads_another_script():
    """Variants (mbpo_robot_sparse, robot_collapse, dreamer_pendulum, mpc_value_error,
    network_choices) import what they share from dyna_robot; contrast_network addresses its
    sources as experiments (``registry.experiment``), never as script modules."""
    assert len(SCRIPTS) > 30
    bad = [p.name for p in SCRIPTS if "experiment_module" in _names_used(ast.parse(p.read_text()))]
    assert not bad, f"scripts that load another script's module: {bad}"



def test_contrast_network_reaches_its_sources_through_the_registry():
    """``registry.contrast_agents`` gives a source's declared contrast agents (a fresh load
    of the script: equal by label, not by identity, to those ``registry.experiment``'s run
    sees) and refuses a script that declares none."""
    import pytest

    from dyna_robot.infra.registry import contrast_agents, experiment
    from dyna_robot.report.neural_dyna import TRAINED_NETWORK

    assert [a.label for a in contrast_agents("sec_4_3_neural_dyna")] == [TRAINED_NETWORK.label]
    labels = [a.label for a in contrast_agents("table_vs_network")]
    assert labels == ["table model / table Q", "network model (to criterion) / table Q"]
    assert experiment("table_vs_network").name == "table_vs_network"
    with pytest.raises(TypeError, match="declares no CONTRAST_AGENTS"):
        contrast_agents("fig_2_world")

# scripts still to be reordered (none: every script reads in order)
NOT_YET_IN_ORDER: set[str] = set()


def _calls(node) -> set[str]:
    return {n.func.id for n in ast.walk(node) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}


def sections(tree: ast.Module) -> list[tuple[str, int]]:
    """(section, line) of each top-level statement that marks one: "imports", "settings"
    (``add_arguments``), "run", "plot", "claims" (a ``Rule(...)`` or a function other than
    ``run`` that makes a claim), "experiment" (``EXPERIMENT`` and ``main``)."""
    marks = []
    for s in tree.body:
        if isinstance(s, (ast.Import, ast.ImportFrom)):
            marks.append(("imports", s.lineno))
        elif isinstance(s, ast.FunctionDef) and s.name in ("add_arguments", "run", "plot"):
            marks.append(({"add_arguments": "settings"}.get(s.name, s.name), s.lineno))
        elif isinstance(s, ast.Assign) and any(getattr(t, "id", None) == "EXPERIMENT" for t in s.targets):
            marks.append(("experiment", s.lineno))
        elif ({"claim_by_rule", "claim"} & _calls(s) and isinstance(s, ast.FunctionDef)) or (
                isinstance(s, ast.Assign) and "Rule" in _calls(s)):
            marks.append(("claims", s.lineno))
    return marks


ORDER = ("imports", "settings", "run", "plot", "claims", "experiment")


def out_of_order(path) -> list[str]:
    marks = sections(ast.parse(path.read_text()))
    return [f"{a} (line {la}) after {b} (line {lb})" for (b, lb), (a, la) in zip(marks, marks[1:])
            if ORDER.index(a) < ORDER.index(b)]


def test_each_script_reads_settings_run_plot_claims_in_that_order():
    """Docstring, imports, settings (constants, agents, ``add_arguments``), ``run``,
    ``plot``, then the claims with their rules, then ``EXPERIMENT``: a reader meets what is
    measured before the thresholds it is judged by."""
    checked = [p for p in SCRIPTS if p.stem not in NOT_YET_IN_ORDER]
    assert len(checked) > 25
    bad = {p.stem: found for p in checked if (found := out_of_order(p))}
    assert not bad, f"scripts out of order: {bad}"


def test_the_order_check_sees_a_rule_before_run(tmp_path):
    script = tmp_path / "x.py"
    script.write_text('"""x"""\nimport numpy\nRULE = Rule(Test("t", lambda m: True))\n\n\n'
                      "def run(args):\n    return {}\n")
    assert out_of_order(script) == ["run (line 6) after claims (line 3)"]
