"""A termination rule of one's own: ``termination=fn(next_obs)`` works for every caller
(numpy and torch), is recorded in config.json by name and must be given again to read a
config back; a named rule is checked against the env it is used with."""

import json

import numpy as np
import pytest
import torch

from dyna_robot.mbpo import MBPOConfig, train
from dyna_robot.mbpo.run import build
from dyna_robot.robot.driver import STREAMS
from dyna_robot.robot.terminations import termination_for
from dyna_robot.seeding import spawn_streams

# SAC's own G = 1 (the maze's defaults on another task are warned of)
PENDULUM = dict(env_id="Pendulum-v1", env_kwargs={"max_episode_steps": 20}, updates_per_step=1)


def upright(next_obs):
    """Pendulum's observation is (cos theta, sin theta, velocity): ends near the top."""
    return next_obs[..., 0] > 0.99


def test_a_function_answers_numpy_and_torch_callers_alike():
    ended = termination_for(upright, MBPOConfig(**PENDULUM, termination=upright).make_env())
    obs = np.array([[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])  # (1, 2, 3): any leading shape
    assert ended(obs).tolist() == [[True, False]]
    answer = ended(torch.tensor(obs, dtype=torch.float32))
    assert isinstance(answer, torch.Tensor) and answer.dtype == torch.bool
    assert answer.tolist() == [[True, False]]


def test_the_function_decides_the_terminal_flags_of_the_replay():
    config = MBPOConfig(**PENDULUM, termination=upright, use_model=False, sac_hidden=8)
    parts = build(config, spawn_streams(0, STREAMS))
    x = np.array([[0.0, 1.0, 0.0]])
    parts.learner.update([0], x, np.zeros((1, 1)), np.zeros(1), np.array([[1.0, 0.0, 0.0]]))
    parts.learner.update([0], x, np.zeros((1, 1)), np.zeros(1), x)
    assert parts.learner.real.terminal[:2].tolist() == [True, False]


def test_a_function_that_answers_in_the_wrong_shape_is_refused_at_build():
    config = MBPOConfig(**PENDULUM, termination=lambda next_obs: next_obs > 0)  # per number
    with pytest.raises(ValueError, match=r"one bool per observation.*\(1,\)"):
        build(config, spawn_streams(0, STREAMS))
    broken = MBPOConfig(**PENDULUM, termination=lambda next_obs: next_obs[..., 7] > 0)
    with pytest.raises(ValueError, match="fails on a batch of Pendulum-v1's observations"):
        build(broken, spawn_streams(0, STREAMS))


def test_config_json_records_the_function_by_name_and_reading_it_needs_it_again(tmp_path):
    config = MBPOConfig(**PENDULUM, termination=upright, use_model=False, total_steps=40,
                        init_steps=40, eval_every=40, eval_episodes=1, checkpoint_every=20,
                        sac_hidden=8)
    first = train(config, seed=0, out_dir=tmp_path, progress=False)["rows"]
    saved = json.loads((tmp_path / "config.json").read_text())["config"]
    assert saved["termination"] == f"function {__name__}.upright"
    with pytest.raises(ValueError, match="termination was the .*upright' function.*pass it again"):
        MBPOConfig.from_dict(saved)
    again = MBPOConfig.from_dict(saved, termination=upright)
    assert again.termination is upright and again.to_dict() == saved
    # a resume given the function again is the same run: its checkpoint is taken up (the
    # rows, their measured seconds included, are the finished run's, not a new run's)
    rows = train(again, seed=0, out_dir=tmp_path, progress=False, resume=True)["rows"]
    assert [(r["step"], r["wall_s"]) for r in rows] == [(r["step"], r["wall_s"]) for r in first]


@pytest.mark.parametrize("rule, settings, named", [
    ("pole_angle", dict(env_id="InvertedDoublePendulum-v5"), "InvertedDoublePendulum-v5"),
    ("pole_angle", dict(env_id="Pendulum-v1"), "Pendulum-v1"),
    ("pole_angle", dict(), "robot maze|RobotMaze"),
    ("none", dict(), "robot maze"),
    ("maze_goal", dict(env_id="Pendulum-v1"), "robot maze")])
def test_a_named_rule_meant_for_another_task_is_refused(rule, settings, named):
    if "Double" in settings.get("env_id", ""):
        pytest.importorskip("mujoco")
    env = MBPOConfig(**settings, termination=rule, updates_per_step=1).make_env()
    with pytest.raises(ValueError, match=f"termination='{rule}'.*") as refused:
        termination_for(rule, env)
    assert any(part in str(refused.value) for part in named.split("|"))


def test_the_named_rules_pass_on_their_own_tasks():
    pytest.importorskip("mujoco")
    env = MBPOConfig(env_id="InvertedPendulum-v5", termination="pole_angle",
                     updates_per_step=1).make_env()
    assert termination_for("pole_angle", env)(np.array([[0.0, 0.5, 0, 0]])).tolist() == [True]
    assert termination_for("auto", MBPOConfig().make_env()) is not None
