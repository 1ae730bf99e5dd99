"""Every error a user can cause is one line and exit status 2, at every entry point: an
experiment script (``experiment.main``), ``dyna-robot`` (``cli.main``) and a failed run of
a sweep; Ctrl-C is one line and status 130; bad arguments are refused by argparse before
any run starts. A bug of the package keeps its traceback."""

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from dyna_robot.errors import DamagedFileError, NonFiniteError, UnsafeFileError
from dyna_robot.infra import cli, sweep
from dyna_robot.store import data_state
from dyna_robot.store.checkpoint import Checkpoint
from dyna_robot.infra.experiment import Experiment, main
from dyna_robot.store.no_follow import replace_with
from dyna_robot.infra.registry import load_experiment
from dyna_robot.report.experience import COLUMNS, load_transitions

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "figures"
INTERRUPTED = "interrupted; the checkpoints are kept, rerun with --resume"


def one_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err, err
    assert "Traceback" not in err
    return err


def toy(raising: BaseException) -> Experiment:
    def run(args):
        raise raising

    return Experiment(name="toy", report_figure="-", title="toy", run=run, plot=lambda r, p: None)


# -- arguments: refused by argparse, before anything runs ------------------------------------

@pytest.mark.parametrize("name, argv, message", [
    ("sutton_barto_fig_8_2", ["--runs", "0"], "argument --runs: must be at least 1, got 0"),
    ("sutton_barto_fig_8_2", ["--runs", "-1"], "argument --runs: must be at least 1, got -1"),
    ("fig_3_lookup_table", ["--trials", "0"], "argument --trials: must be at least 1, got 0"),
    ("mbpo_robot", ["--steps", "-5"], "argument --steps: must be at least 1, got -5"),
    ("mbpo_robot", ["--seeds", "0"], "argument --seeds: must be at least 1, got 0"),
    ("mbpo_robot", ["--device", "bogus"], "argument --device: must be cpu, cuda or cuda:N"),
    ("mbpo_robot", ["--device", "cpu:1"], "argument --device: must be cpu, cuda or cuda:N"),
    ("mbpo_robot", ["--device", "cuda"],
     "argument --device: cuda was asked for, but torch sees no GPU"),
    ("sutton_barto_fig_8_2", ["--out", ""], "argument --out: needs a folder's name"),
])
def test_bad_arguments_are_refused_by_argparse_before_any_run(tmp_path, capsys, monkeypatch,
                                                              name, argv, message):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)  # this machine's GPU aside
    monkeypatch.chdir(tmp_path)  # where --out "" used to write
    out = [] if "--out" in argv else ["--out", str(tmp_path / "out")]
    with pytest.raises(SystemExit) as stop:
        main(load_experiment(name), ["--quick", *argv, *out])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not list(tmp_path.iterdir())  # nothing ran, nothing was written
    with pytest.raises(SystemExit) as stop:  # the same through dyna-robot figure
        cli.main(["figure", name, "--quick", *argv, *out])
    assert stop.value.code == 2 and message in capsys.readouterr().err


def test_reproduce_refuses_an_empty_out_passes_trust_checkpoints_and_exits_2_for_user_errors(
        tmp_path, capsys, monkeypatch):
    with pytest.raises(SystemExit) as stop:
        cli.main(["reproduce", "--quick", "--out", ""])
    assert stop.value.code == 2 and "argument --out" in capsys.readouterr().err
    seen = []  # what each run of the sweep is told, wherever it runs

    def sweep_of(runs, folder, **options):
        seen.append(os.environ.get("DYNA_ROBOT_TRUST_CHECKPOINTS"))
        return sweep.SweepResult()

    monkeypatch.setattr(cli, "run_sweep", sweep_of)
    monkeypatch.setattr(cli.results_page, "write", lambda folder: [])
    for flag in (["--trust-checkpoints"], []):
        cli.main(["reproduce", "--quick", "--out", str(tmp_path), *flag])
    assert seen == ["1", None]
    damaged = {"type": "DamagedFileError", "message": "/x/ck.npz is damaged"}
    for failed, user_errors, code in [({"a": "text"}, {"a": damaged}, 2),  # the user's: 2
                                      ({"a": "text", "b": "trace"}, {"a": damaged}, 1)]:
        monkeypatch.setattr(cli, "run_sweep", lambda runs, folder, **options: sweep.SweepResult(
            failed=failed, user_errors=user_errors))
        assert cli.main(["reproduce", "--quick", "--out", str(tmp_path)]) == code


# -- one line, exit 2 (a user's error) or 130 (Ctrl-C); a bug keeps its traceback -----------

@pytest.mark.parametrize("error, expected", [
    (DamagedFileError("/x/checkpoint.pt is damaged or incomplete: cut"),
     "/x/checkpoint.pt is damaged or incomplete: cut"),
    (UnsafeFileError("/x/old.pt is a checkpoint in the old pickle format"),
     "/x/old.pt is a checkpoint in the old pickle format"),
    (NonFiniteError("the actor's weights are not finite: lower actor_lr"),
     "the actor's weights are not finite: lower actor_lr"),
    (ValueError("/x/sweep/a.json holds run 'a' with\nanother config"),
     "/x/sweep/a.json holds run 'a' with another config"),
    (OSError(errno.ENOSPC, "No space left on device", "/x/metrics.csv"),
     "/x/metrics.csv: No space left on device; free some space (or give another --out) and "
     "rerun with --resume: the checkpoints written so far are kept"),
])
def test_a_user_error_is_one_line_with_exit_status_2(tmp_path, capsys, monkeypatch, error,
                                                    expected):
    code = main(toy(error), ["--out", str(tmp_path)])
    assert code == 2 and one_line(capsys) == f"toy: error: {expected}"
    monkeypatch.setattr(cli, "_list", lambda args: (_ for _ in ()).throw(error))
    assert cli.main(["list"]) == 2 and one_line(capsys) == f"dyna-robot: error: {expected}"


def test_ctrl_c_is_one_line_with_exit_status_130(tmp_path, capsys, monkeypatch):
    assert main(toy(KeyboardInterrupt()), ["--out", str(tmp_path)]) == 130
    assert one_line(capsys) == f"toy: {INTERRUPTED}"
    monkeypatch.setattr(cli, "_list", lambda args: (_ for _ in ()).throw(KeyboardInterrupt()))
    assert cli.main(["list"]) == 130 and one_line(capsys) == f"dyna-robot: {INTERRUPTED}"


def test_a_bug_keeps_its_traceback(tmp_path, monkeypatch):
    with pytest.raises(ZeroDivisionError):
        main(toy(ZeroDivisionError("a bug")), ["--out", str(tmp_path)])
    monkeypatch.setattr(cli, "_list", lambda args: (_ for _ in ()).throw(KeyError("rows")))
    with pytest.raises(KeyError):  # a stray KeyError is a bug, not a user's error
        cli.main(["list"])


# -- --redraw of a JSON that is not the record ---------------------------------------------

def _edited(record: dict, how: str) -> bytes:
    text = json.dumps(record)
    if how == "truncated":
        return text[: len(text) // 2].encode()
    if how == "binary":
        return b"\x89PNG\r\n\x1a\n\x00\xff" + bytes(range(256))
    if how == "a list":
        return json.dumps([record]).encode()
    series = record["series"]
    if how == "series missing":
        del record["series"]
    elif how == "wrong shape":
        series["steps_p25"]["5"] = series["steps_p25"]["5"][:3]
    elif how == "a null inside":
        series["steps_per_episode"]["5"][4] = None
        series["steps_per_episode"]["5"] = [None if i % 2 else v for i, v in
                                            enumerate(series["steps_per_episode"]["5"])]
        series["steps_p25"]["0"] = None
    return json.dumps(record).encode()


@pytest.mark.parametrize("how", ["truncated", "binary", "a list", "series missing", "wrong shape",
                                 "a null inside"])
def test_redraw_of_an_edited_json_is_one_line_naming_the_file(tmp_path, capsys, how):
    record = json.loads((FIGURES / "sutton_barto_fig_8_2.json").read_text())
    path = tmp_path / "sutton_barto_fig_8_2.json"
    path.write_bytes(_edited(record, how))
    code = main(load_experiment("sutton_barto_fig_8_2"), ["--redraw", "--out", str(tmp_path)])
    err = one_line(capsys)
    assert code == 2 and f"--redraw: {path} is not a record sutton_barto_fig_8_2 can draw" in err
    assert "run the experiment again without --redraw" in err
    assert cli.main(["figure", "sutton_barto_fig_8_2", "--redraw", "--out", str(tmp_path)]) == 2
    assert str(path) in one_line(capsys)


# -- a user's error in a sweep's worker comes back as its own class -------------------------

@pytest.mark.parametrize("where", ["a child process", "a thread"])
def test_a_user_error_in_a_sweep_run_comes_back_as_its_class(tmp_path, capsys, where):
    import concurrent.futures as cf

    fn = f"{Path(__file__).parent / '_failing_runs.py'}:failing_run"
    # (a child process each: a bug's failure there is the sweep tests'; two, for the time)
    kinds = ("damaged", "full") if where == "a child process" else ("damaged", "full", "bug")
    runs = [sweep.Run(name=kind, fn=fn, config={"kind": kind, "path": f"/x/{kind}.pt"}, seed=0)
            for kind in kinds]
    options = {"jobs": 2} if where == "a child process" else {
        "executor": cf.ThreadPoolExecutor(max_workers=1), "threads_per_run": None}
    result = sweep.run_sweep(runs, tmp_path / "sweep", **options)
    assert set(result.failed) == set(kinds)
    assert set(result.user_errors) == {"damaged", "full"}  # a bug is not the user's
    damaged, full = result.error("damaged"), result.error("full")
    assert isinstance(damaged, DamagedFileError)
    assert str(damaged) == "run damaged: /x/damaged.pt is damaged or incomplete: cut short"
    assert isinstance(full, OSError) and full.errno == errno.ENOSPC
    assert full.filename == "run full: /x/full.pt"
    lines = capsys.readouterr().err.splitlines()
    assert ("[sweep] FAILED damaged (seed 0): /x/damaged.pt is damaged or incomplete: cut short"
            in lines)
    if "bug" in kinds:  # a bug: its traceback's last line, with the run's configuration
        assert any(line.startswith("[sweep] FAILED bug (fn ") for line in lines)


def test_an_edited_sweep_record_is_one_line_naming_it(tmp_path, capsys):
    """A robot experiment resumed over a sweep record whose configuration was edited."""
    folder = tmp_path / "runs" / "mbpo_robot" / "sweep"
    folder.mkdir(parents=True)
    record = {"name": "mbpo-seed0", "fn": "dyna_robot.robot.multi_seed:sweep_entry",
              "config": {"edited": True}, "seed": 0, "result": {}, "seconds": 1.0}
    (folder / "mbpo-seed0.json").write_text(json.dumps(record))
    code = main(load_experiment("mbpo_robot"), ["--quick", "--resume", "--out", str(tmp_path)])
    err = one_line(capsys)
    assert code == 2 and f"{folder / 'mbpo-seed0.json'} holds run 'mbpo-seed0'" in err


# -- files that name themselves: a full disk, a checkpoint missing a part, a 20-digit cell ---

def test_a_write_on_a_full_disk_names_the_file(tmp_path, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")  # as os.write gives it: no file

    monkeypatch.setattr(data_state, "write", full)
    with pytest.raises(OSError) as caught:
        Checkpoint(tmp_path / "checkpoint.pt", {"seed": 0}).save({"rows": []})
    assert caught.value.errno == errno.ENOSPC
    assert caught.value.filename == str(tmp_path / "checkpoint.pt")
    assert not list(tmp_path.iterdir())  # no half file left
    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OSError) as caught:
        replace_with(tmp_path / "metrics.csv", b"step\n")
    assert caught.value.filename == str(tmp_path / "metrics.csv")


@pytest.mark.slow
def test_a_full_disk_during_a_robot_run_is_one_line(tmp_path, capsys, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(data_state, "write", full)
    code = main(load_experiment("mbpo_robot"), ["--quick", "--steps", "60", "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert code == 2
    assert err == (f"mbpo_robot: error: run mbpo-seed0: {tmp_path}/runs/mbpo_robot/mbpo-seed0/"
                   "checkpoint.pt: No space left on device; free some space (or give another "
                   "--out) and rerun with --resume: the checkpoints written so far are kept")


TINY_MBPO = dict(total_steps=20, init_steps=10, epoch_length=10, max_episode_steps=10,
                 ensemble_size=2, n_elites=2, model_hidden=8, model_layers=1, model_train_freq=10,
                 model_max_epochs=1, rollout_batch=4, sac_hidden=8, sac_batch_size=4,
                 eval_every=1000, eval_episodes=1, checkpoint_every=10)


def _resumed_over(tmp_path, saved: dict, identity: dict):
    from dyna_robot.mbpo import MBPOConfig, train

    Checkpoint(tmp_path / "checkpoint.pt", identity).save(saved)
    with pytest.raises(DamagedFileError, match=rf"{tmp_path / 'checkpoint.pt'} is damaged "
                                               r".*\(KeyError: .*\)") as caught:
        train(MBPOConfig(**TINY_MBPO), seed=0, out_dir=tmp_path, resume=True, progress=False)
    return str(caught.value)


def test_a_robot_checkpoint_missing_a_part_is_damaged_naming_it(tmp_path):
    """This run's identity, a state without its learner, or a learner without its SAC."""
    from dyna_robot.mbpo import MBPOConfig

    identity = {"config": MBPOConfig(**TINY_MBPO).to_dict(), "seed": 0}
    assert "KeyError: 'learner'" in _resumed_over(tmp_path, {}, identity)
    assert "KeyError: 'sac'" in _resumed_over(tmp_path, {"learner": {}}, identity)


@pytest.mark.slow
def test_a_robot_checkpoint_without_its_rows_is_damaged_naming_it(tmp_path):
    from dyna_robot.mbpo import MBPOConfig, train

    train(MBPOConfig(**TINY_MBPO), seed=0, out_dir=tmp_path, progress=False)
    saved = Checkpoint(tmp_path / "checkpoint.pt").load()
    identity = saved.pop("identity")
    del saved["rows"]
    assert "KeyError: 'rows'" in _resumed_over(tmp_path, saved, identity)


def test_an_experience_cell_of_20_digits_names_its_line(tmp_path):
    path = tmp_path / "experience.csv"
    row = ["1"] * len(COLUMNS)
    path.write_text(",".join(COLUMNS) + "\n" + ",".join(row) + "\n"
                    + ",".join(["12345678901234567890"] + row[1:]) + "\n")
    with pytest.raises(DamagedFileError, match=rf"{path}, line 3: {COLUMNS[0]} = "
                                               r"12345678901234567890 is too large"):
        load_transitions(path)


# -- a direct script run ---------------------------------------------------------------------

@pytest.mark.slow
def test_a_direct_script_run_over_a_damaged_checkpoint_is_one_line(tmp_path):
    """``python experiments/sec_4_3_neural_dyna.py --checkpoint-dir ck`` with a checkpoint
    cut short (it used to print a 30-line traceback)."""
    ck = tmp_path / "ck"
    ck.mkdir()
    (ck / "report_s_network.npz").write_bytes(b"PK\x03\x04cut short")
    done = subprocess.run([sys.executable, str(ROOT / "experiments" / "sec_4_3_neural_dyna.py"),
                           "--quick", "--runs", "1", "--trials", "3", "--checkpoint-dir", str(ck),
                           "--out", str(tmp_path / "out")],
                          capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 2
    assert done.stderr.strip().splitlines()[-1].startswith(
        f"sec_4_3_neural_dyna: error: {ck / 'report_s_network.npz'} is damaged or incomplete")
    assert "Traceback" not in done.stderr
