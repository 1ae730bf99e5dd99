"""Files the package reads back -- experience CSVs and run checkpoints -- when they are
damaged, cut short or out of range: one ``DamagedFileError`` (a ``ValueError``) that names
the file and says what to do, never a raw decode, pickle or index error."""

import pickle
import re

import numpy as np
import pytest
import torch

from dyna_robot.errors import DamagedFileError
from dyna_robot.store.checkpoint import Checkpoint
from dyna_robot.report.experience import TransitionLog, load_transitions, truncate_transitions

torch.set_num_threads(1)


def write_rows(path, n=3, **log_args):
    """``n`` well-formed rows in a 6 x 9 maze, written by the package's own writer."""
    with TransitionLog(path, **log_args) as log:
        for step in range(n):
            log.write(0, 0, step, step, 2, step % 4, -1.0 if step == 1 else 0.0, step + 1, 2)
    return path.read_text()


def named(path):
    """A pattern for a message that names ``path`` itself (not its temporary file)."""
    return re.escape(str(path)) + r"(?!\.tmp)"


# -- experience files --------------------------------------------------------------


@pytest.mark.parametrize("junk", [b"\x89PNG\r\n\x1a\n\x00\xff\xfe", b"lane,trial\xff\n"])
def test_binary_junk_is_a_damaged_file_naming_it(tmp_path, junk):
    path = tmp_path / "experience.csv"
    path.write_bytes(junk)
    with pytest.raises(DamagedFileError, match=named(path)) as caught:
        load_transitions(path)
    assert not isinstance(caught.value, UnicodeDecodeError)
    assert "not text" in str(caught.value) and "delete" in str(caught.value)


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "NaN"])
def test_a_non_finite_reward_is_refused_naming_the_line(tmp_path, bad):
    path = tmp_path / "experience.csv"
    path.write_text(write_rows(path).replace("-1.0", bad))
    with pytest.raises(DamagedFileError, match=named(path) + r", line 3: reward = .* is not finite"):
        load_transitions(path)


@pytest.mark.parametrize("column, value, message", [
    ("action", 9, r"line 3: action = 9 is outside 0\.\.3"),
    ("action", -1, r"line 3: action = -1 is outside 0\.\.3"),
    ("x", -2, r"line 3: x = -2 is below 0"),
    ("lane", -1, r"line 3: lane = -1 is below 0"),
])
def test_values_out_of_range_are_refused_without_a_maze(tmp_path, column, value, message):
    path = tmp_path / "experience.csv"
    lines = write_rows(path).split("\n")
    header = lines[0].split(",")
    fields = lines[2].split(",")
    fields[header.index(column)] = str(value)
    lines[2] = ",".join(fields)
    path.write_text("\n".join(lines))
    with pytest.raises(DamagedFileError, match=named(path) + ", " + message):
        load_transitions(path)


def test_a_cell_outside_the_maze_is_refused_when_the_maze_is_known(tmp_path):
    path = tmp_path / "experience.csv"
    path.write_text(write_rows(path).replace("\n0,0,1,1,2,", "\n0,0,1,99,2,"))
    assert load_transitions(path)["x"][1] == 99  # without the maze, 99 may be a column
    with pytest.raises(DamagedFileError, match=named(path) + r", line 3: x = 99 is outside "
                                                             r"0\.\.8 \(the maze has 9 columns\)"):
        load_transitions(path, shape=(6, 9))
    path.write_text(write_rows(path).replace(",2\n", ",6\n", 1))  # next_y = 6 of 6 rows
    with pytest.raises(DamagedFileError, match=r"line 2: next_y = 6 is outside 0\.\.5"):
        load_transitions(path, shape=(6, 9))
    with pytest.raises(DamagedFileError, match=r"next_y = 6"):
        TransitionLog(path, append=True, shape=(6, 9))


def test_the_writer_refuses_a_row_the_reader_would_refuse_and_writes_nothing(tmp_path):
    path = tmp_path / "experience.csv"
    text = write_rows(path)
    with TransitionLog(path, append=True, shape=(6, 9)) as log:
        for bad in [dict(reward=float("nan")), dict(action=9), dict(x=[0, 9])]:
            row = dict(lane=0, trial=0, step=5, x=0, y=0, action=0, reward=0.0, next_x=0,
                       next_y=0) | bad
            with pytest.raises(ValueError, match=named(path)):
                log.write(**row)
        assert log.rows_written == 3
    assert path.read_text() == text


def test_truncating_a_short_file_says_so_naming_the_file_not_its_temporary(tmp_path):
    path = tmp_path / "experience.csv"
    text = write_rows(path)
    for cut in (text, text + "0,0,3,3"):  # three rows, and three and half a row
        path.write_text(cut)
        with pytest.raises(DamagedFileError, match=named(path) + " holds 3 complete rows, but "
                                                   "the saved state was taken after 5") as caught:
            truncate_transitions(path, 5)
        assert "not intact" not in str(caught.value) and "delete" in str(caught.value)
        assert path.read_text() == cut  # left as it was
        assert not path.with_name(path.name + ".tmp").exists()


def test_truncating_names_the_file_and_its_own_line_for_a_bad_kept_row(tmp_path):
    path = tmp_path / "experience.csv"
    path.write_text(write_rows(path).replace("-1.0", "nan"))
    with pytest.raises(DamagedFileError, match=named(path) + ", line 3: reward"):
        truncate_transitions(path, 2)
    assert not path.with_name(path.name + ".tmp").exists()
    # rows after the kept ones may be anything an interruption left, junk bytes included
    path.write_bytes(write_rows(path).encode() + b"0,0,3,\xff\xfe")
    data = truncate_transitions(path, 3)
    assert len(data["lane"]) == 3 and path.read_text() == write_rows(tmp_path / "again.csv")


def test_an_empty_experience_file_is_refused_naming_it(tmp_path):
    path = tmp_path / "experience.csv"
    path.write_bytes(b"")
    with pytest.raises(DamagedFileError, match=named(path) + ", line 1: the header"):
        load_transitions(path)
    with pytest.raises(DamagedFileError, match=named(path) + ", line 1: the header"):
        truncate_transitions(path, 2)


# -- checkpoints -------------------------------------------------------------------


def a_checkpoint(path):
    """A checkpoint written by the package's writer, holding what runs hold."""
    checkpoint = Checkpoint(path, {"seed": 0})
    checkpoint.save({"q": np.arange(500.0), "net": torch.randn(20, 20),
                     "rng": np.random.default_rng(0).bit_generator.state, "rows": [{"step": 1}]})
    return checkpoint


@pytest.mark.parametrize("keep", [0.0, 0.01, 0.5, 0.99])
def test_a_cut_checkpoint_is_a_damaged_file_naming_it_and_what_to_do(tmp_path, keep):
    path = tmp_path / "checkpoint.pt"
    checkpoint = a_checkpoint(path)
    data = path.read_bytes()
    path.write_bytes(data[:int(len(data) * keep)])
    with pytest.raises(DamagedFileError, match=named(path) + " is damaged or incomplete") as caught:
        checkpoint.load()
    message = str(caught.value)
    assert "--resume" in message and f"delete {path}" in message
    assert isinstance(caught.value, ValueError)  # the command line prints it as one line


def test_a_file_that_is_not_a_saved_state_is_a_damaged_file(tmp_path):
    path = tmp_path / "state.npz"
    path.write_bytes(b"rows,of,text\n")
    with pytest.raises(DamagedFileError, match=named(path) + r".*not a saved state"):
        Checkpoint(path).load()
    np.savez(tmp_path / "real.npz", a=np.arange(3))  # a real .npz (a zip) is not ours either
    with pytest.raises(DamagedFileError, match=named(tmp_path / "real.npz")):
        Checkpoint(tmp_path / "real.npz").load()
    path.write_bytes(pickle.dumps([1, 2, 3]))  # an old pickled one: trusted, it is checked too
    with pytest.raises(DamagedFileError, match=named(path) + r".*holds a list"):
        Checkpoint(path, trust=True).load()


def test_a_save_that_fails_midway_leaves_the_old_checkpoint_and_no_temporary(tmp_path):
    path = tmp_path / "checkpoint.pt"
    checkpoint = a_checkpoint(path)
    before = path.read_bytes()
    with pytest.raises(TypeError):
        checkpoint.save({"q": np.arange(10_000.0), "bad": lambda: None})  # not data: refused
    assert path.read_bytes() == before
    assert not path.with_name(path.name + ".tmp").exists()
    assert checkpoint.load()["rows"] == [{"step": 1}]


@pytest.mark.slow  # runs a report script in a subprocess twice: 6-10 s
def test_a_report_run_with_a_cut_checkpoint_names_it(tmp_path):
    from dyna_robot.report.neural_dyna import TRAINED_NETWORK, build_agent
    from dyna_robot.report.run_by_trial import run_trials
    from dyna_robot.worlds import GridWorld

    world = GridWorld(bump_reward=-1.0)

    def go():
        rng = np.random.default_rng(6)
        model, learner = build_agent(TRAINED_NETWORK, world, 2, rng,
                                     experience_path=tmp_path / "exp.csv")
        try:
            return run_trials(world, model, learner, n_trials=2, n_hypothetical=20, rng=rng,
                              planning="after_trial", checkpoint=tmp_path / "state.npz",
                              max_steps_per_trial=200)
        finally:
            model.close()

    go()
    path = tmp_path / "state.npz"
    path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(DamagedFileError, match=named(path) + " is damaged"):
        go()
    path.unlink()  # what the message says to do: the run starts afresh
    assert go()["steps"].shape == (2, 2)


def test_a_robot_run_with_a_cut_checkpoint_names_it_and_starts_over_without_resume(tmp_path):
    from dyna_robot.mbpo import MBPOConfig, train
    from dyna_robot.mbpo.run import load_run

    config = MBPOConfig(total_steps=120, init_steps=100, epoch_length=100, max_episode_steps=50,
                        ensemble_size=3, n_elites=2, model_hidden=32, model_layers=2,
                        model_train_freq=50, model_max_epochs=5, rollout_batch=16,
                        rollout_max_length=3, rollout_min_epoch=1, rollout_max_epoch=2,
                        updates_per_step=1, sac_hidden=32, sac_batch_size=32, eval_every=100,
                        eval_episodes=2, checkpoint_every=100)
    train(config, seed=0, out_dir=tmp_path, progress=False)
    path = tmp_path / "checkpoint.pt"
    path.write_bytes(path.read_bytes()[:-10])
    metrics = (tmp_path / "metrics.csv").read_text()
    with pytest.raises(DamagedFileError, match=named(path) + " is damaged or incomplete"):
        train(config, seed=0, out_dir=tmp_path, resume=True, progress=False)
    assert (tmp_path / "metrics.csv").read_text() == metrics  # nothing touched
    with pytest.raises(DamagedFileError, match=named(path)):
        load_run(tmp_path, config, seed=0)
    train(config, seed=0, out_dir=tmp_path, progress=False)  # without --resume: afresh
    assert Checkpoint(path).load()["identity"]["seed"] == 0
