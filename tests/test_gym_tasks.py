"""MBPO, SAC and MPC on any Gymnasium task with continuous actions: the public
``train`` with ``env_id``, sizes read from the spaces, actions rescaled, the named
termination function, return for every task and success where the task reports it."""

import numpy as np
import pytest
import torch

from dyna_robot.mbpo import MBPOConfig, train
from dyna_robot.mbpo.run import QUICK
from dyna_robot.mpc import MPCConfig
from dyna_robot.mpc import train as train_mpc
from dyna_robot.mpc.run import QUICK as MPC_QUICK
from dyna_robot.robot.terminations import maze_goal, never, pole_angle, termination_for
from dyna_robot.robot.world import RobotWorld

PENDULUM = dict(env_id="Pendulum-v1", termination="none")


@pytest.mark.parametrize("use_model", [False, True])
def test_sac_and_mbpo_train_on_pendulum_through_the_public_api(tmp_path, use_model):
    config = MBPOConfig(**PENDULUM, **{**QUICK, "total_steps": 250}, use_model=use_model)
    result = train(config, seed=0, out_dir=tmp_path, progress=False)
    rows = result["rows"]
    assert rows[-1]["step"] == 250 and rows[-1]["updates"] > 0
    returns = [r["eval_return"] for r in rows]
    assert np.isfinite(returns).all() and max(returns) <= 0  # Pendulum's reward is <= 0
    assert all(np.isnan(r["eval_success"]) for r in rows)  # Pendulum reports no success
    if use_model:
        assert rows[-1]["model_fits"] >= 1 and rows[-1]["model_buffer"] > 0


def test_mpc_plans_on_pendulum(tmp_path):
    config = MPCConfig(**PENDULUM, **{**MPC_QUICK, "total_steps": 150, "init_steps": 100})
    rows = train_mpc(config, seed=0, out_dir=tmp_path, progress=False)["rows"]
    assert rows[-1]["step"] == 150 and rows[-1]["plans"] > 0


@pytest.mark.slow  # a Dreamer run on Pendulum: 4-7 s
def test_dreamer_learns_from_a_gymnasium_tasks_state(tmp_path):
    """Dreamer from state on Pendulum (3 numbers, 1 action) through the public train:
    the world model and actor are sized from the task's spaces and both update."""
    from dyna_robot.dreamer import DreamerConfig
    from dyna_robot.dreamer import train as train_dreamer
    from dyna_robot.dreamer.run import QUICK as DREAMER_QUICK

    config = DreamerConfig(**PENDULUM, **{**DREAMER_QUICK, "total_steps": 200, "init_steps": 60,
                                          "max_episode_steps": 200, "eval_every": 200})
    assert config.obs_shape == (3,)
    rows = train_dreamer(config, seed=0, out_dir=tmp_path, progress=False)["rows"]
    assert rows[-1]["step"] == 200 and rows[-1]["model_updates"] > 0 and rows[-1]["updates"] > 0
    assert np.isfinite(rows[-1]["eval_return"]) and rows[-1]["eval_return"] <= 0
    with pytest.raises(ValueError, match="pixels"):
        DreamerConfig(**PENDULUM, observation="pixels")


def test_the_world_reads_sizes_and_rescales_actions():
    world = RobotWorld(MBPOConfig(**PENDULUM), np.random.SeedSequence(0))
    assert world.dimensions == (3, 1)
    space = world.env.action_space
    assert np.all(space.low == -1) and np.all(space.high == 1)  # torque in [-2, 2], rescaled
    x = world.reset([0])
    x2, r, terminated = world.step([0], x, np.array([[1.0]]), None)
    assert x2.shape == (1, 3) and x2.dtype == np.float64 and not terminated[0]
    maze = RobotWorld(MBPOConfig(), np.random.SeedSequence(0))
    assert maze.dimensions == (4, 2)


def test_termination_functions_know_their_tasks():
    obs = np.array([[0.0, 0.1, 0, 0], [0.0, -0.3, 0, 0], [0.0, np.nan, 0, 0]])
    assert pole_angle(obs).tolist() == [False, True, True]
    assert pole_angle(torch.tensor(obs)).tolist() == [False, True, True]
    assert never(obs).tolist() == [False] * 3 and never(torch.tensor(obs)).tolist() == [False] * 3
    ended = maze_goal(6, 9, (0, 8))
    assert ended(np.array([[8.5 / 9, 0.5 / 6, 0, 0], [0.5 / 9, 0.5 / 6, 0, 0]])).tolist() == [True, False]
    with pytest.raises(ValueError, match="name the rule"):  # a task must say how it ends
        termination_for("auto", MBPOConfig(**PENDULUM).make_env())


def test_tasks_the_agents_cannot_run_are_refused():
    with pytest.raises(ValueError, match="registered Gymnasium id"):
        MBPOConfig(env_id="Pendulm-v1")
    with pytest.raises(ValueError, match="Box"):
        MBPOConfig(env_id="CartPole-v1", termination="none").make_env()
    with pytest.raises(ValueError, match="termination"):
        MBPOConfig(**{**PENDULUM, "termination": "goal"})


@pytest.mark.slow  # several seconds: the full suite runs it
def test_the_sb3_reference_runs_with_our_settings_and_reports_as_our_driver(tmp_path):
    """Stable-Baselines3's SAC at an MBPOConfig's SAC settings, rows with the driver's
    columns: evaluations at 0 and every eval_every steps, gradient updates counted."""
    pytest.importorskip("stable_baselines3")
    from dyna_robot.mbpo.sb3_reference import SB3SACConfig, train as train_sb3

    config = SB3SACConfig(**PENDULUM, total_steps=450, init_steps=100, eval_every=150,
                          eval_episodes=2, sac_hidden=32, sac_batch_size=32)
    rows = train_sb3(config, seed=0, out_dir=tmp_path, progress=False)["rows"]
    # at the first trial boundary (every 200 steps) after each 150 steps, as the driver does
    assert [r["step"] for r in rows] == [0, 200, 400, 450]
    assert rows[0]["updates"] == 0 and rows[-1]["updates"] > 0
    assert all(np.isfinite(r["eval_return"]) and r["eval_return"] <= 0 for r in rows)
    assert (tmp_path / "metrics.csv").exists()
    again = train_sb3(config, seed=0, out_dir=tmp_path / "again", progress=False)["rows"]
    assert [r["eval_return"] for r in again] == [r["eval_return"] for r in rows]  # seeded


@pytest.mark.slow  # several seconds: the full suite runs it
def test_a_run_stops_once_solved_and_a_saved_run_from_before_the_setting_still_matches(tmp_path):
    """``stop_return``: the driver and the SB3 reference end a run once ``stop_evaluations``
    evaluations in a row reach it; the first of them is where the run reached it. A run
    saved before the setting existed is the same run (its default is the old behaviour)."""
    from dyna_robot.infra.robot_runs import same_spec

    config = MBPOConfig(**PENDULUM, **{**QUICK, "total_steps": 1000, "eval_every": 100},
                        use_model=False, stop_return=-1e9, stop_evaluations=2)
    rows = train(config, seed=0, out_dir=tmp_path / "ours", progress=False)["rows"]
    assert [r["step"] for r in rows] == [0, 200]  # two evaluations at any return: stop
    never = MBPOConfig(**{**config.to_dict(), "stop_return": 0.0})  # Pendulum's returns are < 0
    assert not never.solved(rows) and config.solved(rows)
    pytest.importorskip("stable_baselines3")
    from dyna_robot.mbpo.sb3_reference import SB3SACConfig, train as train_sb3

    sb3 = SB3SACConfig(**PENDULUM, total_steps=1000, init_steps=100, eval_every=150,
                       eval_episodes=2, sac_hidden=32, sac_batch_size=32, stop_return=-1e9,
                       stop_evaluations=2)
    assert [r["step"] for r in train_sb3(sb3, seed=0, out_dir=tmp_path / "sb3",
                                         progress=False)["rows"]] == [0, 200]

    mine = {"run_module": config.RUN_MODULE, "config": MBPOConfig().to_dict(), "label": "x"}
    old = {**mine, "config": {k: v for k, v in mine["config"].items()
                              if k not in ("stop_return", "stop_evaluations")}}
    assert same_spec(old, mine)
    assert not same_spec({**old, "config": {**old["config"], "total_steps": 7}}, mine)
    assert not same_spec({**old, "label": "y"}, mine)
    assert same_spec({**old, "run_dir": "/elsewhere/run", "progress": False}, mine)  # moved


@pytest.mark.slow  # SAC and MPC runs, two tasks: 4-7 s (test_time_limits.py: a fast non-terminal check)
def test_a_time_out_is_stored_as_a_state_to_bootstrap_from_and_a_fall_as_terminal(tmp_path):
    """A time-out is not a terminal state. Pendulum's episodes only end by its
    200-step limit: no stored transition is terminal. InvertedPendulum's end when the pole
    falls: those transitions are terminal, and only those."""
    from dyna_robot.mbpo.run import load_run

    pendulum = MBPOConfig(**PENDULUM, **{**QUICK, "total_steps": 450}, use_model=False)
    train(pendulum, seed=0, out_dir=tmp_path / "p", progress=False)
    real = load_run(tmp_path / "p", pendulum, 0)[0].real.all()
    assert len(real["terminal"]) == 450 and not real["terminal"].any()  # 2 time-outs passed

    cartpole = MBPOConfig(env_id="InvertedPendulum-v5", termination="pole_angle",
                          **{**QUICK, "total_steps": 200}, use_model=False)
    train(cartpole, seed=0, out_dir=tmp_path / "ip", progress=False)
    real = load_run(tmp_path / "ip", cartpole, 0)[0].real.all()
    fell = np.abs(real["next_obs"][:, 1]) > 0.2
    assert fell.any() and (real["terminal"] == fell).all()
