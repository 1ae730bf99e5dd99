"""One writer per run folder, never through a planted link, and a metrics file that holds
exactly the rows the checkpoint counts after a resume: what a run's folder can rely on
when runs share it, crash, or sit in a folder others can write to."""

import csv
import os
import socket
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import torch

from dyna_robot.store.checkpoint import Checkpoint
from dyna_robot.store.no_follow import PlantedLinkError
from dyna_robot.store.output import (OutputLocked, output_lock, run_folder_lock, start_afresh,
                                     write_atomic)
from dyna_robot.mbpo import MBPOConfig, train
from dyna_robot.report.experience import TransitionLog

torch.set_num_threads(1)

# five evaluations (steps 0, 100, 200, 300, 350) and a checkpoint every 100 steps
TINY = dict(total_steps=350, init_steps=100, epoch_length=100, max_episode_steps=50,
            ensemble_size=3, n_elites=2, model_hidden=32, model_layers=2, model_train_freq=50,
            model_max_epochs=5, rollout_batch=16, rollout_max_length=3, rollout_min_epoch=1,
            rollout_max_epoch=2, updates_per_step=1, sac_hidden=32, sac_batch_size=32,
            eval_every=100, eval_episodes=2, checkpoint_every=100)
TIMING = ("wall_s", "cpu_s")  # the only cells two runs of one seed may differ in


def run(out_dir, **kwargs):
    return train(MBPOConfig(**TINY), seed=3, out_dir=out_dir, progress=False, **kwargs)


def metrics(path):
    """The metrics file's rows, the timing cells aside (as text: exactly what is there)."""
    with open(path, newline="") as f:
        return [{k: v for k, v in row.items() if k not in TIMING} for row in csv.DictReader(f)]


def same(a, b):
    """Whether two saved states are equal, array for array."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, torch.Tensor):
        return torch.equal(a, b)
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    return a == b or (a != a and b != b)  # NaN


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    """An uninterrupted run: its result, metrics rows and final checkpoint."""
    out = tmp_path_factory.mktemp("whole")
    result = run(out)
    return {"out": out, "result": result, "metrics": metrics(out / "metrics.csv"),
            "text": (out / "metrics.csv").read_text(),
            "saved": Checkpoint(out / "checkpoint.pt").load()}


# -- one writer per run folder -------------------------------------------------------

HOLDER = textwrap.dedent("""
    import sys
    from dyna_robot.store.output import run_folder_lock
    with run_folder_lock(sys.argv[1]):
        print("held", flush=True)
        sys.stdin.readline()
""")


def test_a_second_writer_of_a_run_folder_is_refused_naming_the_first(tmp_path):
    """Two writers into one run folder (two direct ``train`` calls, or ``mbpo_robot`` and
    ``model_error_compounding`` sharing a run) interleaved their rows; the second is
    now refused, with one line naming the holder's process, host and start."""
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(tmp_path)], text=True,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(OutputLocked) as caught:
            run(tmp_path)
        message = str(caught.value)
        assert "\n" not in message and f"process {holder.pid} on {socket.gethostname()}" in message
        assert "started" in message and str(tmp_path) in message
        assert not (tmp_path / "metrics.csv").exists()  # nothing written by the refused one
        with pytest.raises(OutputLocked):  # nor is the folder emptied for a fresh start
            start_afresh(tmp_path)
    finally:
        holder.communicate("\n", timeout=30)
    assert run(tmp_path)["rows"]  # the lock is free again once its holder is done


def test_a_fresh_start_empties_the_folder_but_its_lock(tmp_path):
    (tmp_path / "old").mkdir()
    (tmp_path / "checkpoint.pt").write_text("an old run's")
    with run_folder_lock(tmp_path):
        pass
    start_afresh(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == [".run.lock"]


def test_a_fresh_start_does_not_empty_a_folder_a_planted_link_points_to(tmp_path):
    (tmp_path / "precious").mkdir()
    (tmp_path / "precious" / "thesis.tex").write_text("years of work")
    (tmp_path / "mbpo-seed0").symlink_to(tmp_path / "precious")
    with pytest.raises(PlantedLinkError, match="mbpo-seed0 is a symbolic link"):
        start_afresh(tmp_path / "mbpo-seed0")
    assert (tmp_path / "precious" / "thesis.tex").read_text() == "years of work"


# -- planted links -------------------------------------------------------------------


@pytest.fixture
def target(tmp_path):
    """A file of the user's that a planted link points at."""
    path = tmp_path / "precious.txt"
    path.write_text("the user's own file\n")
    return path


def untouched(target) -> bool:
    return target.read_text() == "the user's own file\n"


def test_a_planted_lock_link_is_refused_and_its_target_untouched(tmp_path, target):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / ".run.lock").symlink_to(target)
    with pytest.raises(PlantedLinkError, match="is a symbolic link") as caught:
        run(tmp_path / "run")
    message = str(caught.value)
    assert "\n" not in message and str(tmp_path / "run" / ".run.lock") in message
    (tmp_path / ".toy.lock").symlink_to(target)  # an experiment's lock
    with pytest.raises(PlantedLinkError):
        with output_lock(tmp_path, "toy"):
            pass
    (tmp_path / ".dangling.lock").symlink_to(tmp_path / "nowhere")  # a link to nothing yet
    with pytest.raises(PlantedLinkError):
        with output_lock(tmp_path, "dangling"):
            pass
    assert untouched(target) and not (tmp_path / "nowhere").exists()


def test_a_planted_temporary_link_is_refused_and_its_target_untouched(tmp_path, target):
    path = tmp_path / "checkpoint.pt"
    Checkpoint(path, {"seed": 0}).save({"rows": []})
    before = path.read_bytes()
    (tmp_path / "checkpoint.pt.tmp").symlink_to(target)
    with pytest.raises(PlantedLinkError, match="checkpoint.pt.tmp"):
        Checkpoint(path, {"seed": 0}).save({"rows": [1]})
    assert untouched(target) and path.read_bytes() == before
    json_path = tmp_path / "result.json"
    (tmp_path / f".result.json.{os.getpid()}.tmp").symlink_to(target)  # write_atomic's
    with pytest.raises(PlantedLinkError):
        write_atomic(json_path, "{}")
    assert untouched(target) and not json_path.exists()


def test_a_leftover_temporary_file_of_a_crashed_save_is_replaced(tmp_path):
    path = tmp_path / "checkpoint.pt"
    (tmp_path / "checkpoint.pt.tmp").write_bytes(b"half a checkpoint")
    Checkpoint(path, {"seed": 0}).save({"rows": [1]})
    assert Checkpoint(path, {"seed": 0}).load()["rows"] == [1]
    assert not (tmp_path / "checkpoint.pt.tmp").exists()


def test_a_run_never_writes_through_a_link_in_place_of_its_files(tmp_path, target):
    """metrics.csv and config.json are replaced by renames (the link itself goes, not its
    target); an experience file is opened without following a link."""
    (tmp_path / "run").mkdir()
    for name in ("metrics.csv", "config.json"):
        (tmp_path / "run" / name).symlink_to(target)
    run(tmp_path / "run")
    assert untouched(target)
    assert not (tmp_path / "run" / "metrics.csv").is_symlink()
    (tmp_path / "experience.csv").symlink_to(target)
    with pytest.raises(PlantedLinkError):
        TransitionLog(tmp_path / "experience.csv")
    assert untouched(target)


# -- metrics.csv rebuilt from the checkpoint on resume ---------------------------------


def resumed_after(out, whole):
    """Resume the run in ``out``; check its metrics file and state are the uninterrupted
    run's, every row once."""
    result = run(out, resume=True)
    rows = metrics(out / "metrics.csv")
    assert rows == whole["metrics"]
    assert [r["step"] for r in rows] == ["0", "100", "200", "300", "350"]
    assert [r["step"] for r in result["rows"]] == [r["step"] for r in whole["result"]["rows"]]
    return result


def test_a_run_stopped_midway_resumes_to_the_uninterrupted_run(tmp_path, monkeypatch, whole):
    """Stopped after a row was written but before the checkpoint that would count it,
    with an earlier row lost too: the resumed file and state are the uninterrupted run's."""
    original, calls = Checkpoint.save, []

    def stop_at_the_third(self, state):
        calls.append(len(state["rows"]))
        if len(calls) == 3:
            raise KeyboardInterrupt  # Ctrl-C (or a crash) before the third checkpoint
        original(self, state)

    monkeypatch.setattr(Checkpoint, "save", stop_at_the_third)
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path)
    monkeypatch.setattr(Checkpoint, "save", original)
    lines = (tmp_path / "metrics.csv").read_text().splitlines(keepends=True)
    assert len(lines) == 1 + 4  # rows 0..300; the checkpoint counts 0, 100, 200
    (tmp_path / "metrics.csv").write_text("".join(lines[:2] + lines[3:]))  # row 100 lost too
    resumed_after(tmp_path, whole)
    assert same(Checkpoint(tmp_path / "checkpoint.pt").load()["learner"], whole["saved"]["learner"])
    assert same(Checkpoint(tmp_path / "checkpoint.pt").load()["model"], whole["saved"]["model"])


@pytest.mark.parametrize("damage", ["deleted", "cut to one row", "rows beyond", "rows doubled"])
def test_resume_rebuilds_the_metrics_file_from_the_checkpoint(tmp_path, whole, damage):
    for name in ("metrics.csv", "config.json", "checkpoint.pt"):  # a copy of the finished run
        (tmp_path / name).write_bytes((whole["out"] / name).read_bytes())
    path = tmp_path / "metrics.csv"
    lines = whole["text"].splitlines(keepends=True)
    if damage == "deleted":
        path.unlink()
    elif damage == "cut to one row":
        path.write_text("".join(lines[:2]))
    elif damage == "rows beyond":
        path.write_text("".join(lines + lines[-2:]))
    else:
        path.write_text("".join(lines[:1] + [line for line in lines[1:] for _ in (0, 1)]))
    resumed_after(tmp_path, whole)
    assert path.read_text() == whole["text"]  # the very file, timing cells included


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="names an fd through /proc")
def test_every_row_is_on_disk_before_the_checkpoint_that_counts_it(tmp_path, monkeypatch):
    synced = []
    real_fsync, original = os.fsync, Checkpoint.save

    def fsync(fd):
        synced.append(os.readlink(f"/proc/self/fd/{fd}"))
        real_fsync(fd)

    def save(self, state):
        rows_synced = synced.count(str(tmp_path / "metrics.csv"))
        assert rows_synced == len(state["rows"])  # each row fsync'd once, before this save
        assert len(metrics(tmp_path / "metrics.csv")) == len(state["rows"])
        original(self, state)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(Checkpoint, "save", save)
    run(tmp_path)
    assert synced.count(str(tmp_path / "metrics.csv")) == 5


def test_an_experiment_sharing_a_run_being_written_stops_with_one_line(tmp_path, capsys):
    """``model_error_compounding`` resumes ``mbpo_robot``'s runs: while one is being written
    (here: its lock held), it stops at once with one line naming the holder, exit 2."""
    from dyna_robot.infra.experiment import main
    from dyna_robot.infra.registry import load_experiment

    folder = tmp_path / "runs" / "mbpo_robot" / "mbpo-seed0"
    folder.mkdir(parents=True)
    with run_folder_lock(folder):
        code = main(load_experiment("model_error_compounding"), ["--quick", "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err and f"process {os.getpid()}" in err
    assert not (folder / "metrics.csv").exists()
