"""The experiments' protocol by name: the registered training world (random starts) and
``robot.scoring.evaluate``, which scores any policy with SB3's ``predict`` as the
experiments score their runs."""

import gymnasium as gym
import numpy as np
import pytest

import dyna_robot  # noqa: F401  (registers the ids)
from dyna_robot.robot.config import RobotRunConfig
from dyna_robot.robot.evaluation_protocol import ROBOT_PROTOCOL
from dyna_robot.robot.scoring import episode_seeds, evaluate, evaluation_cells
from dyna_robot.worlds.maze import dyna_maze, spread_cells
from dyna_robot.worlds.registration import TRAIN_ID


def _cell(env) -> tuple:
    return tuple(int(v) for v in env.unwrapped.world.cell())


def test_the_training_id_starts_at_random_cells_from_the_reset_seed():
    env = gym.make(TRAIN_ID)
    starts = []
    for seed in range(12):
        env.reset(seed=seed)
        starts.append(_cell(env))
    assert len(set(starts)) >= 6  # not S every time
    assert dyna_maze().goal not in starts
    for seed in (0, 7):  # the same seed, the same start
        env.reset(seed=seed)
        assert _cell(env) == starts[seed]
    env.reset(seed=3, options={"cell": (5, 7)})
    assert _cell(env) == (5, 7)
    assert env.spec.max_episode_steps == RobotRunConfig().max_episode_steps


def test_the_training_id_is_the_robot_experiments_world():
    by_name = gym.make(TRAIN_ID)
    ours = RobotRunConfig(**ROBOT_PROTOCOL).make_env()  # as every robot experiment makes it
    a, _ = by_name.reset(seed=11)
    b, _ = ours.reset(seed=11)
    for _ in range(15):
        np.testing.assert_array_equal(a, b)
        a, ra, *_ = by_name.step(np.array([-0.4, 0.9]))
        b, rb, *_ = ours.step(np.array([-0.4, 0.9]))
        assert ra == rb


def test_the_evaluation_cells_are_the_protocols_twenty_spread_cells():
    cells = evaluation_cells()
    assert len(cells) == 20 == len(set(cells))
    assert cells == [tuple(c) for c in spread_cells(dyna_maze(), 20)]
    assert cells[:3] == [(0, 1), (0, 3), (0, 5)] and cells[-1] == (5, 7)


def _by_hand(model, episodes: int, seed: int) -> tuple[float, float]:
    """The protocol played on the registered id with SB3's own predict, no package code."""
    env = gym.make(TRAIN_ID)
    successes, returns = [], []
    for episode_seed, cell in zip(episode_seeds(seed, episodes), evaluation_cells(episodes)):
        obs, _ = env.reset(seed=episode_seed, options={"cell": cell})
        total, done, info = 0.0, False, {}
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            done = terminated or truncated
        successes.append(float(info["is_success"]))
        returns.append(total)
    return float(np.mean(successes)), float(np.mean(returns))


@pytest.mark.slow  # SB3 builds its first policy in seconds (its lazy imports), the scoring is fast
def test_evaluate_scores_an_sb3_policy_as_the_protocol_plays_it():
    sb3 = pytest.importorskip("stable_baselines3")
    model = sb3.SAC("MlpPolicy", gym.make(TRAIN_ID), seed=3, ent_coef="auto_0.1", buffer_size=100,
                    policy_kwargs=dict(net_arch=[16, 16]), device="cpu")
    scored = evaluate(model, episodes=2, seed=2)
    assert 0.0 <= scored["success"] <= 1.0
    assert scored["cells"] == evaluation_cells(2) and scored["seed"] == 2
    assert (scored["success"], scored["return"]) == pytest.approx(_by_hand(model, 2, 2), abs=1e-9)
    # other noise seeds are other trials: the score depends on the seed it is given
    assert evaluate(model, episodes=2, seed=5)["return"] != scored["return"]


class _Steering:
    """A policy of a few lines with SB3's predict and a state: it pushes along the state
    it carries (its first observation's position, towards G at the top right), so a
    wrong carry (a state kept from another trial, or none) changes its trials."""

    def predict(self, obs, state=None, episode_start=None, deterministic=False):
        obs = np.asarray(obs)
        if state is None or np.asarray(episode_start).any():
            state = obs[:, :2].copy()
        direction = np.array([1.0, 1.0]) - state
        return np.clip(direction * 3.0, -1.0, 1.0), state


def test_evaluate_starts_a_policys_state_afresh_at_each_trial():
    policy = _Steering()
    scored = evaluate(policy, episodes=3, seed=0)
    env = gym.make(TRAIN_ID)
    returns = []
    for episode_seed, cell in zip(episode_seeds(0, 3), evaluation_cells(3)):
        obs, _ = env.reset(seed=episode_seed, options={"cell": cell})
        state, total, done = obs[None, :2].copy(), 0.0, False
        while not done:
            action = np.clip((np.array([1.0, 1.0]) - state) * 3.0, -1.0, 1.0)[0]
            obs, reward, terminated, truncated, _ = env.step(action)
            total, done = total + float(reward), terminated or truncated
        returns.append(total)
    assert scored["return"] == pytest.approx(np.mean(returns), abs=1e-9)
