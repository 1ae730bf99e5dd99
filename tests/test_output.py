"""Where a run writes: the folder checked before the work, one run of an experiment per
folder at a time, the JSON written whole and before the PNG, OS errors as one line."""

import json
import os

import pytest

from dyna_robot.infra import cli
from dyna_robot.infra.experiment import REPRODUCED, Experiment, claim, main
from dyna_robot.store.output import (OutputError, OutputLocked, output_lock, prepare_output_dir,
                                     write_atomic)


def toy(calls, plot=None) -> Experiment:
    """An experiment that records that it ran, with a plot that can be made to fail."""
    def run(args):
        calls.append(args.seed)
        return {"series": {"x": [1, 2]}, "config": {}, "claims": [claim("c", REPRODUCED, "e")],
                "timing": {"cpu_s": 1.5}}

    def draw(record, path):
        if plot is not None:
            plot()
        path.write_bytes(b"png")
    return Experiment(name="toy", report_figure="-", title="toy", run=run, plot=draw)


def test_a_folder_that_cannot_be_used_is_refused_before_the_work(tmp_path, capsys, monkeypatch):
    calls = []
    a_file = tmp_path / "file"
    a_file.write_text("x")
    assert main(toy(calls), ["--out", str(a_file)]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err
    assert main(toy(calls), ["--out", str(a_file / "sub")]) == 2
    assert "is a file, so no folder can be made" in capsys.readouterr().err

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")
    monkeypatch.setattr("dyna_robot.store.output.tempfile.TemporaryFile", denied)
    assert main(toy(calls), ["--out", str(tmp_path / "ro")]) == 2
    err = capsys.readouterr().err
    assert "cannot write into this folder" in err and len(err.strip().splitlines()) == 1
    assert calls == []  # nothing ran: the check comes first


def test_the_json_is_kept_when_the_png_cannot_be_written(tmp_path, capsys):
    def fail():
        raise PermissionError(13, "Permission denied", str(tmp_path / "toy.png"))
    assert main(toy([], plot=fail), ["--out", str(tmp_path)]) == 2
    record = json.loads((tmp_path / "toy.json").read_text())
    assert record["verdict"] == REPRODUCED and not (tmp_path / "toy.png").exists()
    assert "toy.png: Permission denied" in capsys.readouterr().err


def test_measured_times_go_to_runtime_not_the_series(tmp_path):
    main(toy([]), ["--out", str(tmp_path)])
    record = json.loads((tmp_path / "toy.json").read_text())
    assert record["runtime"]["measured"] == {"cpu_s": 1.5} and "timing" not in record


def test_a_second_run_into_the_same_folder_is_refused_naming_the_first(tmp_path, capsys):
    calls = []
    with output_lock(tmp_path, "toy"):
        assert main(toy(calls), ["--out", str(tmp_path)]) == 2
        with pytest.raises(OutputLocked, match=f"process {os.getpid()}"):
            with output_lock(tmp_path, "toy"):
                pass
        with output_lock(tmp_path, "other"):  # another experiment may share the folder
            pass
    err = capsys.readouterr().err
    assert "already being run into this folder by process" in err and calls == []
    assert main(toy(calls), ["--out", str(tmp_path)]) == 0 and calls == [0]  # free again


def test_an_interrupted_write_leaves_the_old_file_whole(tmp_path, monkeypatch):
    path = tmp_path / "r.json"
    write_atomic(path, "old")

    def crash(src, dst):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr("dyna_robot.store.output.os.replace", crash)
    with pytest.raises(OSError, match="No space"):
        write_atomic(path, "new")
    assert path.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["r.json"]


def test_bad_seed_and_out_are_one_line_errors(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(toy([]), ["--seed", "-1"])
    assert exit_.value.code == 2
    assert "argument --seed: must be a non-negative integer, got -1" in capsys.readouterr().err
    a_file = tmp_path / "f"
    a_file.write_text("")
    assert cli.main(["reproduce", "--quick", "--out", str(a_file)]) == 2
    assert "dyna-robot:" in capsys.readouterr().err
    with pytest.raises(OutputError):
        prepare_output_dir(a_file)
