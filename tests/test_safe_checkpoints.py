"""Checkpoints that cannot run code: a planted pickle whose reading would run a command is
refused through every path that loads a checkpoint, and is read only when trusted; the
data-only format keeps everything a run saves, exactly, and checks the run's identity
before reading anything else."""

import json
import os
import pickle
import re
import sys

import numpy as np
import pytest
import torch

from dyna_robot.errors import DamagedFileError, UnsafeFileError
from dyna_robot.store.checkpoint import TRUST_VARIABLE, Checkpoint, trusting

torch.set_num_threads(1)

TINY = dict(total_steps=120, init_steps=100, epoch_length=100, max_episode_steps=50,
            ensemble_size=3, n_elites=2, model_hidden=32, model_layers=2, model_train_freq=50,
            model_max_epochs=5, rollout_batch=16, rollout_max_length=3, rollout_min_epoch=1,
            rollout_max_epoch=2, updates_per_step=1, sac_hidden=32, sac_batch_size=32,
            eval_every=100, eval_episodes=2, checkpoint_every=100)


class Payload:
    """What an attacker pickles: unpickling it calls ``open(marker, "w")``, which makes
    the marker file -- any call could stand in its place (a shell command)."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return open, (self.marker, "w")


def plant(path, marker, identity=None):
    """A pickled checkpoint at ``path`` (as the older versions wrote them) with a payload."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pickle.dumps({"identity": identity, "payload": Payload(marker)}))


def refused(marker) -> bool:
    """Whether the payload did not run."""
    return not marker.exists()


# -- the format --------------------------------------------------------------------


def test_everything_a_run_saves_comes_back_exactly(tmp_path):
    net = torch.nn.Linear(3, 2)
    net(torch.randn(4, 3)).sum().backward()
    optimiser = torch.optim.Adam(net.parameters())
    optimiser.step()
    state = {"q": np.arange(6.0).reshape(2, 3), "f32": np.float32(2.5), "i": np.int64(-7),
             "u8": np.zeros((2, 3), np.uint8), "big": 2 ** 127 + 5, "nan": float("nan"),
             "rng": np.random.default_rng(0).bit_generator.state, "optim": optimiser.state_dict(),
             "net": net.state_dict(), "finished": [(1.5, True), (-2.0, False)],
             "bf16": torch.randn(3).to(torch.bfloat16), "generator": torch.Generator().get_state(),
             "grad": torch.zeros(2, requires_grad=True), None: "a None key", 3: "an int key"}
    checkpoint = Checkpoint(tmp_path / "c.pt", {"seed": 0, "hidden": (8, 8)})
    checkpoint.save(state)
    back = checkpoint.load()
    assert back["identity"] == {"seed": 0, "hidden": (8, 8)}  # a tuple stays a tuple
    assert back.keys() == {**state, "identity": 0}.keys()
    assert type(back["f32"]) is np.float32 and back["f32"] == 2.5
    assert type(back["i"]) is np.int64 and back["i"] == -7
    assert back["big"] == 2 ** 127 + 5 and np.isnan(back["nan"])
    assert back["rng"] == state["rng"] and back["finished"] == state["finished"]
    np.testing.assert_array_equal(back["q"], state["q"])
    assert back["u8"].dtype == np.uint8
    assert back["optim"]["param_groups"] == optimiser.state_dict()["param_groups"]
    for k, v in optimiser.state_dict()["state"][0].items():  # integer keys, tensors
        assert torch.equal(back["optim"]["state"][0][k], v)
    for k, v in net.state_dict().items():
        assert torch.equal(back["net"][k], v)
    assert back["bf16"].dtype == torch.bfloat16 and torch.equal(back["bf16"], state["bf16"])
    assert torch.equal(back["generator"], state["generator"]) and back["grad"].requires_grad


def test_what_cannot_be_saved_as_data_is_refused_when_saving_naming_where(tmp_path):
    checkpoint = Checkpoint(tmp_path / "c.pt", {"seed": 0})
    with pytest.raises(TypeError, match=re.escape("state['learner']['bad']: a function")):
        checkpoint.save({"learner": {"bad": lambda: None}})
    with pytest.raises(TypeError, match="array of Python objects"):
        checkpoint.save({"rows": np.array([{"a": 1}], dtype=object)})
    assert not (tmp_path / "c.pt").exists() and not (tmp_path / "c.pt.tmp").exists()


def test_the_identity_is_checked_before_the_state_is_read(tmp_path):
    path = tmp_path / "c.pt"
    Checkpoint(path, {"seed": 1}).save({"x": np.arange(3)})
    # the state entries cut away: a run of another seed is told so, not that it is damaged
    import zipfile
    with zipfile.ZipFile(path) as z:
        kept = {n: z.read(n) for n in ("format.npy", "identity.npy")}
    with zipfile.ZipFile(path, "w") as z:
        for name, data in kept.items():
            z.writestr(name, data)
    with pytest.raises(ValueError, match="belongs to another run"):
        Checkpoint(path, {"seed": 0}).load()
    with pytest.raises(DamagedFileError, match="cannot be read back"):
        Checkpoint(path, {"seed": 1}).load()


def test_a_forged_archive_with_a_pickled_array_does_not_run_it(tmp_path):
    """The one ``.npy`` that holds a pickle, an object array, is refused by numpy itself."""
    path, marker = tmp_path / "c.pt", tmp_path / "ran"
    Checkpoint(path, {"seed": 0}).save({"x": np.arange(3)})
    import zipfile
    with zipfile.ZipFile(path) as z:
        entries = {n: z.read(n) for n in z.namelist()}
    forged = tmp_path / "forged.npy"
    np.save(forged, np.array([Payload(marker)], dtype=object), allow_pickle=True)
    entries["0.npy"] = forged.read_bytes()
    with zipfile.ZipFile(path, "w") as z:
        for name, data in entries.items():
            z.writestr(name, data)
    with pytest.raises(DamagedFileError, match="cannot be read back"):
        Checkpoint(path, {"seed": 0}).load()
    assert refused(marker)


# -- a planted pickle, through every path that loads a checkpoint --------------------


def test_a_planted_pickle_is_refused_with_how_to_remake_it(tmp_path):
    path, marker = tmp_path / "checkpoint.pt", tmp_path / "ran"
    plant(path, marker, {"seed": 0})
    with pytest.raises(UnsafeFileError) as caught:
        Checkpoint(path, {"seed": 0}).load()
    message = str(caught.value)
    assert "\n" not in message and str(path) in message
    assert "without --resume" in message and "--trust-checkpoints" in message
    assert isinstance(caught.value, ValueError)  # the command line prints it as one line
    assert refused(marker)


def test_an_old_checkpoint_is_read_only_when_trusted(tmp_path, monkeypatch):
    path = tmp_path / "checkpoint.pt"
    path.write_bytes(pickle.dumps({"identity": {"seed": 0}, "rows": [{"step": 1}]}))
    with pytest.raises(UnsafeFileError):
        Checkpoint(path, {"seed": 0}).load()
    assert Checkpoint(path, {"seed": 0}, trust=True).load()["rows"] == [{"step": 1}]
    with trusting(True):  # --trust-checkpoints: this process and the workers it starts
        assert os.environ[TRUST_VARIABLE] == "1"
        assert Checkpoint(path, {"seed": 0}).load()["rows"] == [{"step": 1}]
        with pytest.raises(UnsafeFileError):  # the API's own word comes first
            Checkpoint(path, {"seed": 0}, trust=False).load()
    assert TRUST_VARIABLE not in os.environ
    with pytest.raises(ValueError, match="another run"):  # trusted, but still checked
        Checkpoint(path, {"seed": 1}, trust=True).load()


def test_a_robot_run_does_not_resume_a_planted_pickle(tmp_path):
    from dyna_robot.mbpo import MBPOConfig, train
    from dyna_robot.mbpo.run import load_run

    marker = tmp_path / "ran"
    plant(tmp_path / "run" / "checkpoint.pt", marker)
    config = MBPOConfig(**TINY)
    with pytest.raises(UnsafeFileError, match="old pickle format"):
        train(config, seed=0, out_dir=tmp_path / "run", resume=True, progress=False)
    with pytest.raises(UnsafeFileError):  # load_parts: the collapse replays, the model checks
        load_run(tmp_path / "run", config, seed=0)
    assert refused(marker)


def _experiment_args(name, argv):
    from dyna_robot.infra.experiment import parser_for
    from dyna_robot.infra.registry import load_experiment

    experiment = load_experiment(name)
    return experiment, parser_for(experiment).parse_args(argv)


@pytest.mark.slow  # runs mbpo_robot over a planted pickle: 2-3 s
def test_the_robot_experiments_do_not_resume_a_planted_pickle(tmp_path):
    """``mbpo_robot --resume``, and ``model_error_compounding``, which resumes the run
    folders it finds under ``--out`` without being asked."""
    from dyna_robot.infra.experiment import run_experiment
    from dyna_robot.infra.robot_runs import run_dir_of

    marker = tmp_path / "ran"
    experiment, args = _experiment_args("mbpo_robot",
                                        ["--quick", "--out", str(tmp_path), "--resume"])
    for label in sys.modules["dyna_robot_experiments.mbpo_robot"].agents(args):  # every run's
        plant(run_dir_of(args, "mbpo_robot", label, 0) / "checkpoint.pt", marker)
    with pytest.raises(UnsafeFileError, match="run mbpo-seed0: .*old pickle format"):
        run_experiment(experiment, args)
    assert refused(marker)
    experiment, args = _experiment_args("model_error_compounding",
                                        ["--quick", "--out", str(tmp_path)])
    with pytest.raises(UnsafeFileError):
        run_experiment(experiment, args)
    assert refused(marker)


def test_the_neural_dyna_checkpoints_do_not_run_a_planted_pickle(tmp_path):
    from dyna_robot.infra.experiment import run_experiment

    marker = tmp_path / "ran"
    experiment, args = _experiment_args("sec_4_3_neural_dyna",
                                        ["--quick", "--out", str(tmp_path / "out"),
                                         "--checkpoint-dir", str(tmp_path / "ck")])
    for agent in sys.modules["dyna_robot_experiments.sec_4_3_neural_dyna"].AGENTS:  # every one
        plant(tmp_path / "ck" / f"{re.sub(r'[^a-z0-9]+', '_', agent.short)}.npz", marker)
    with pytest.raises(UnsafeFileError):
        run_experiment(experiment, args)
    assert refused(marker)


def test_a_checkpoint_of_the_new_format_is_what_a_run_resumes(tmp_path):
    """A finished run resumed returns at once, with its rows, from its data-only checkpoint."""
    from dyna_robot.mbpo import MBPOConfig, train

    config = MBPOConfig(**TINY)
    whole = train(config, seed=0, out_dir=tmp_path, progress=False)
    assert (tmp_path / "checkpoint.pt").read_bytes()[:2] == b"PK"  # a zip of arrays and JSON
    again = train(config, seed=0, out_dir=tmp_path, resume=True, progress=False)
    assert json.dumps(again["rows"]) == json.dumps(whole["rows"])
