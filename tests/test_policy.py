"""A trained robot agent as a policy object (``robot.policy``): loaded from its run folder,
``predict`` on one observation or a batch, saved and loaded back unchanged, trained further
to a larger budget, and played by ``dyna-robot play``."""

import json

import numpy as np
import pytest
import torch

from dyna_robot.dreamer import DreamerConfig
from dyna_robot.dreamer import train as train_dreamer
from dyna_robot.infra.cli import main as cli
from dyna_robot.mbpo import MBPOConfig
from dyna_robot.mbpo import train as train_mbpo
from dyna_robot.mbpo.run import build as build_mbpo
from dyna_robot.mpc import MPCConfig
from dyna_robot.mpc import train as train_mpc
from dyna_robot.robot.driver import STREAMS, read_metrics
from dyna_robot.robot.policy import load, train_further
from dyna_robot.robot.scoring import evaluate
from dyna_robot.seeding import spawn_streams

torch.set_num_threads(1)

# runs of a few dozen steps with tiny networks, the protocol's starts: enough to learn
# something (weights that differ from an untrained agent's), not to learn the maze
PROTOCOL = dict(start="random", eval_starts="spread")
MBPO_RUN = dict(PROTOCOL, total_steps=60, init_steps=30, epoch_length=100, max_episode_steps=30,
                ensemble_size=2, n_elites=2, model_hidden=16, model_layers=1, model_train_freq=30,
                model_max_epochs=2, rollout_batch=8, rollout_max_length=2, updates_per_step=1,
                sac_hidden=16, sac_batch_size=16, eval_every=30, eval_episodes=3,
                checkpoint_every=30)
MPC_RUN = dict(PROTOCOL, total_steps=40, init_steps=20, max_episode_steps=20, ensemble_size=2,
               n_elites=2, model_hidden=16, model_layers=1, model_train_freq=20,
               model_max_epochs=2, horizon=3, candidates=16, cem_iterations=1, eval_every=40,
               eval_episodes=2, checkpoint_every=40)
DREAMER_RUN = dict(PROTOCOL, deter=16, stoch=4, classes=4, hidden=16, layers=1, cnn_depth=4,
                   image_size=16, batch_size=2, seq_len=4, horizon=3, imagine_starts=4,
                   reward_bins=41, observation="state", total_steps=40, init_steps=20,
                   max_episode_steps=20, eval_every=40, eval_episodes=2, checkpoint_every=40)
OBS = np.array([[0.1, 0.5, 0.0, 0.0], [0.5, 0.2, 0.1, -0.1], [0.9, 0.9, 0.0, 0.3]], np.float32)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """One finished run folder of each agent with a checkpoint."""
    root = tmp_path_factory.mktemp("runs")
    train_mbpo(MBPOConfig(**MBPO_RUN), seed=4, out_dir=root / "mbpo", progress=False)
    train_mpc(MPCConfig(**MPC_RUN), seed=5, out_dir=root / "mpc", progress=False)
    train_dreamer(DreamerConfig(**DREAMER_RUN), seed=6, out_dir=root / "dreamer", progress=False)
    return root


@pytest.mark.parametrize("agent", ["mbpo", "mpc", "dreamer"])
def test_a_saved_policy_loads_back_and_predicts_the_same(runs, tmp_path, agent):
    policy = load(runs / agent)
    assert policy.seed == json.loads((runs / agent / "config.json").read_text())["seed"]
    policy.save(tmp_path / "copy")  # before any predict: MPC's search draws from its generator
    again = load(tmp_path / "copy")
    first, _ = policy.predict(OBS, deterministic=True)
    second, _ = again.predict(OBS, deterministic=True)
    np.testing.assert_array_equal(first, second)
    assert again.steps == policy.steps == policy.config.total_steps
    assert (tmp_path / "copy" / "metrics.csv").read_text() == (runs / agent / "metrics.csv").read_text()
    with pytest.raises(FileExistsError, match="holds a run already"):
        policy.save(tmp_path / "copy")


def test_the_loaded_policy_is_the_trained_one_not_a_fresh_agent(runs):
    policy = load(runs / "mbpo")
    fresh = build_mbpo(policy.config, spawn_streams(policy.seed, STREAMS)).learner
    assert not np.allclose(policy.predict(OBS)[0], fresh.mean_action(OBS))
    # the run's own evaluation, replayed from the folder: its last row, to the last digit
    last = read_metrics(runs / "mbpo" / "metrics.csv")[-1]
    scored = evaluate(policy, episodes=MBPO_RUN["eval_episodes"])
    assert (scored["success"], scored["return"]) == (last["eval_success"], last["eval_return"])


def test_predict_takes_one_observation_or_a_batch(runs):
    mbpo = load(runs / "mbpo")
    batch, state = mbpo.predict(OBS)
    assert batch.shape == (3, 2) and state is None and np.all(np.abs(batch) <= 1)
    one, state = mbpo.predict(OBS[1])
    assert one.shape == (2,) and state is None
    np.testing.assert_allclose(one, batch[1], rtol=1e-6, atol=1e-7)
    sampled, _ = mbpo.predict(OBS, deterministic=False)
    assert sampled.shape == (3, 2) and not np.allclose(sampled, batch)
    with pytest.raises(ValueError, match="one observation of shape"):
        mbpo.predict(np.zeros(5))


def test_dreamer_carries_its_latent_state_within_a_trial_and_restarts_it(runs):
    dreamer = load(runs / "dreamer")
    fresh, state = dreamer.predict(OBS)
    assert fresh.shape == (3, 2) and state[0].shape[0] == 3 and state[1].shape == (3, 2)
    carried, _ = dreamer.predict(OBS, state=state)
    assert not np.allclose(carried, fresh)  # the state filtered so far changes the action
    restarted, _ = dreamer.predict(OBS, state=state, episode_start=[True, False, True])
    np.testing.assert_allclose(restarted[[0, 2]], fresh[[0, 2]], rtol=1e-6)
    np.testing.assert_allclose(restarted[1], carried[1], rtol=1e-6)
    one, one_state = dreamer.predict(OBS[0])
    assert one.shape == (2,) and one_state[0].shape[0] == 1


def test_a_finished_run_is_trained_further_and_nothing_else_changes(tmp_path):
    settings = dict(MBPO_RUN, total_steps=40, eval_every=20, checkpoint_every=20)
    before = train_mbpo(MBPOConfig(**settings), seed=2, out_dir=tmp_path, progress=False)["rows"]
    after = train_further(tmp_path, 80, progress=False)["rows"]
    assert load(tmp_path).steps == 80 and after[-1]["step"] == 80
    kept = [(r["step"], r["eval_return"], r["updates"]) for r in before]
    assert [(r["step"], r["eval_return"], r["updates"]) for r in after[:len(before)]] == kept
    more = [r["step"] for r in after[len(before):]]  # the run went on from its rows
    assert more and all(40 < step <= 80 for step in more)
    assert json.loads((tmp_path / "config.json").read_text())["config"]["total_steps"] == 80
    with pytest.raises(ValueError, match="not cut back"):
        train_further(tmp_path, 60, progress=False)
    with pytest.raises(ValueError, match="another run"):  # another setting is another run
        train_mbpo(MBPOConfig(**dict(settings, total_steps=100, gamma=0.9)), seed=2,
                   out_dir=tmp_path, resume=True, progress=False)


def test_play_scores_a_run_and_writes_a_gif(runs, tmp_path, capsys):
    from PIL import Image

    gif = tmp_path / "trial.gif"
    assert cli(["play", str(runs / "mbpo"), "--episodes", "2", "--gif", str(gif)]) == 0
    out = capsys.readouterr().out
    assert "of 2 trials from the spread cells" in out and "wrote" in out
    with Image.open(gif) as image:
        assert image.n_frames > 2  # an animation, one frame per step
    assert cli(["play", str(tmp_path / "nothing")]) == 2
    assert "no config.json" in capsys.readouterr().err
    kept = tmp_path / "committed"  # as a committed run folder: no checkpoint
    kept.mkdir()
    (kept / "config.json").write_text((runs / "mbpo" / "config.json").read_text())
    assert cli(["play", str(kept)]) == 2
    assert "no checkpoint.pt in" in capsys.readouterr().err


@pytest.mark.parametrize("agent", ["mbpo", "mpc", "dreamer"])
def test_a_folder_that_names_no_agent_is_read_by_its_settings(runs, tmp_path, agent):
    """Folders written before config.json named the agent's module."""
    load(runs / agent).save(tmp_path / "old")
    record = json.loads((tmp_path / "old" / "config.json").read_text())
    assert record.pop("run_module") == f"dyna_robot.{agent}.run"
    (tmp_path / "old" / "config.json").write_text(json.dumps(record))
    assert load(tmp_path / "old").run_module == f"dyna_robot.{agent}.run"


def test_the_package_names_load_and_evaluate_without_importing_them_first():
    import dyna_robot
    from dyna_robot.robot import policy, scoring

    assert dyna_robot.load is policy.load and dyna_robot.evaluate is scoring.evaluate
    with pytest.raises(AttributeError, match="no attribute 'predict'"):
        dyna_robot.predict
