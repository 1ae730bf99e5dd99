"""The command's help says what a user can run, and a quick run claims no verdict."""

import pytest

from dyna_robot.infra import cli


def test_figure_help_lists_every_experiment_name(capsys):
    with pytest.raises(SystemExit) as done:
        cli.main(["figure", "--help"])
    assert done.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    for name in ("fig_2_world", "sec_5_neural_q", "contrast_network", "mbpo_robot"):
        assert name in text
    assert "figure NAME --help" in text


def test_compare_help_shows_the_options_it_passes_on(capsys):
    with pytest.raises(SystemExit) as done:
        cli.main(["compare", "--help"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert "--runs" in out and "--trials" in out and "--quick" in out


def test_reproduce_uses_every_core_by_default(capsys):
    with pytest.raises(SystemExit):
        cli.main(["reproduce", "--help"])
    assert "this machine's cores" in capsys.readouterr().out


def test_a_quick_run_prints_no_verdict(tmp_path, capsys):
    assert cli.main(["figure", "fig_2_world", "--quick", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "quick run, no verdict" in out and "reproduced" not in out
