"""The committed example run folder (figures/runs/example/sac-seed0): the one run folder that
keeps its checkpoint, so that `dyna-robot play` works on a fresh clone (README, "The robot as
a Gymnasium task")."""

import hashlib
import re

import pytest

from dyna_robot.infra.cli import main as cli
from dyna_robot.infra.experiment import FIGURES_DIR
from dyna_robot.robot.driver import read_metrics

EXAMPLE = FIGURES_DIR / "runs" / "example" / "sac-seed0"
KEPT = ("checkpoint.pt", "config.json", "metrics.csv")


def digests() -> dict[str, str]:
    return {name: hashlib.sha256((EXAMPLE / name).read_bytes()).hexdigest() for name in KEPT}


def test_the_example_folder_is_a_small_whole_run():
    assert all((EXAMPLE / name).is_file() for name in KEPT)
    assert (EXAMPLE / "checkpoint.pt").stat().st_size < 2_000_000  # kept in git: small
    rows = read_metrics(EXAMPLE / "metrics.csv")
    assert rows[-1]["step"] == 3000 and rows[-1]["eval_success"] == 1.0  # trained, not random


@pytest.mark.slow  # loads torch's SAC and plays 2 trials with rendering: 2-5 s
def test_play_scores_the_committed_example_and_writes_a_gif(tmp_path, capsys):
    from PIL import Image

    before = digests()
    gif = tmp_path / "example.gif"
    assert cli(["play", str(EXAMPLE), "--episodes", "2", "--gif", str(gif)]) == 0
    out = capsys.readouterr().out
    success = re.search(r"success ([0-9.]+) \((\d+) of 2 trials from the spread cells\)", out)
    assert success, out
    assert int(success.group(2)) >= 1  # a trained policy; an untrained one reaches G from neither
    assert "reached G" in out
    with Image.open(gif) as image:
        assert image.n_frames > 2  # an animation, one frame per step
    assert digests() == before  # playing reads the folder and writes nothing into it
