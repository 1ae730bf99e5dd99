"""A Gymnasium task's own time limit ends the training trials of every robot agent (SAC,
MBPO, MPC, Dreamer share ``robot.world``), and a time-out is stored as non-terminal: the
learners bootstrap from the last state of a cut trial."""

import numpy as np
import pytest

import dyna_robot.dreamer.run
import dyna_robot.mbpo.run
import dyna_robot.mpc.run

from dyna_robot.dyna import run_dyna
from dyna_robot.mbpo import MBPOConfig, train
from dyna_robot.mpc import MPCConfig
from dyna_robot.robot.driver import STREAMS
from dyna_robot.seeding import numpy_generator, spawn_streams

LIMIT = 20  # Pendulum-v1 made with a 20-step TimeLimit, shorter than the config's 200
SHORT = dict(env_id="Pendulum-v1", termination="none", env_kwargs={"max_episode_steps": LIMIT})
TINY = {"mbpo": dict(ensemble_size=2, n_elites=1, model_hidden=8, sac_hidden=8, rollout_batch=4),
        "mpc": dict(ensemble_size=2, n_elites=1, model_hidden=8, candidates=4),
        "dreamer": dict(deter=8, stoch=2, classes=2, hidden=8, reward_bins=11)}


def test_max_episode_steps_defaults_to_the_tasks_own_limit():
    assert MBPOConfig().max_episode_steps == 200  # the robot maze keeps its own
    sac = dict(updates_per_step=1)  # SAC's own G (the maze's on another task is warned of)
    assert MBPOConfig(env_id="Pendulum-v1", termination="none", **sac).max_episode_steps == 200
    assert MBPOConfig(env_id="InvertedPendulum-v5", termination="pole_angle",
                      **sac).max_episode_steps == 1000
    assert MBPOConfig(**SHORT, **sac).max_episode_steps == LIMIT  # gymnasium.make's keyword wins
    assert MBPOConfig(**SHORT, **sac, max_episode_steps=7).max_episode_steps == 7  # given: kept
    assert MPCConfig(env_id="Pendulum-v1", termination="none").to_dict()["max_episode_steps"] == 200


@pytest.mark.parametrize("agent", ["mbpo", "mpc", "dreamer"])
def test_the_envs_time_limit_ends_training_trials_and_is_not_terminal(agent):
    run = {"mbpo": dyna_robot.mbpo.run, "mpc": dyna_robot.mpc.run, "dreamer": dyna_robot.dreamer.run}[agent]
    # the config's own limit (200) is longer than the env's: the env's must end the trials;
    # init_steps beyond the trials keeps every agent acting at random, cheaply
    config = run.CONFIG(**SHORT, **TINY[agent], max_episode_steps=200, init_steps=1000)
    parts = run.build(config, spawn_streams(0, STREAMS))
    result = run_dyna(parts.world, parts.model, parts.learner, n_trials=3,
                      rng=numpy_generator(np.random.SeedSequence(1)), n_hypothetical=0,
                      max_steps_per_trial=config.max_episode_steps, skip_idle_planning=False)
    assert result.steps_per_trial.tolist() == [[LIMIT] * 3]
    assert result.truncated.all()  # cut, not ended at a goal
    parts.world.reset([0])  # the loop resets after the last trial: that records it
    assert [f[2] for f in parts.world.finished] == [LIMIT] * 3
    # the time-outs are stored as non-terminal
    if agent == "dreamer":
        stored = parts.model.replay
        assert len(stored) == 3 * (LIMIT + 1) and not stored.is_terminal[:len(stored)].any()
        assert stored.is_first[:len(stored)].sum() == 3  # three episodes, each opened once
    else:
        real = parts.learner.real
        assert len(real) == 3 * LIMIT and not real.terminal[:len(real)].any()


def test_a_training_run_counts_the_trials_the_env_cut(tmp_path):
    config = MBPOConfig(**SHORT, use_model=False, total_steps=100, init_steps=100,
                        max_episode_steps=200, eval_every=100, eval_episodes=1,
                        checkpoint_every=0, sac_hidden=8)
    rows = train(config, seed=0, out_dir=tmp_path, progress=False)["rows"]
    assert rows[-1]["step"] == 100 and rows[-1]["trials"] == 100 // LIMIT
    assert rows[-1]["eval_steps"] == LIMIT  # evaluation episodes are as long
