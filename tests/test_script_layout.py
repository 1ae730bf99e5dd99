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
