import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env

import dyna_robot  # noqa: F401  (registers the ids)
from dyna_robot.worlds import RIGHT, UP


def test_registered_env_passes_gymnasiums_checker():
    env = gym.make("DynaRobot/GridMaze-v0", p=0.8, bump_reward=-1.0)
    check_env(env.unwrapped, skip_render_check=True)


def test_reset_seed_makes_episodes_repeatable():
    def episode(seed):
        env = gym.make("DynaRobot/GridMaze-v0", p=0.5)
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        trace = [obs]
        for _ in range(50):
            obs, *_ = env.step(env.action_space.sample())
            trace.append(obs)
        return trace

    assert episode(3) == episode(3)
    assert episode(3) != episode(4)


def test_reaching_the_goal_ends_the_trial_with_reward_one():
    env = gym.make("DynaRobot/GridMaze-v0", render_mode="ansi")
    obs, _ = env.reset(seed=0)
    # the 14-step shortest path: down x2, right x3, up, right x5, up x3
    from dyna_robot.worlds import DOWN
    path = [DOWN, DOWN, RIGHT, RIGHT, RIGHT, UP, RIGHT, RIGHT, RIGHT, RIGHT, RIGHT, UP, UP, UP]
    for i, a in enumerate(path):
        obs, reward, terminated, truncated, _ = env.step(a)
        assert terminated == (i == len(path) - 1)
    assert reward == 1.0 and obs == env.unwrapped.world.goal_state
    assert "R" in env.render()


def test_bad_action_is_an_error():
    env = gym.make("DynaRobot/GridMaze-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(7)
