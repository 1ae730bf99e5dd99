"""Bad values refused where they enter, with a ValueError naming the argument (or, for a
diverging learner, a NonFiniteError naming the update and what to lower), rather than
accepted (action -1 read as LEFT, a robot placed outside the maze) or failing later with
an error that names neither."""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch

import dyna_robot.worlds.registration  # noqa: F401  (registers the Gymnasium ids)
from dyna_robot.dreamer import DreamerConfig
from dyna_robot.dreamer.behavior import ActorCritic
from dyna_robot.errors import NonFiniteError
from dyna_robot.worlds.grid import MOVES, GridWorld, GridWorldPerLane
from dyna_robot.worlds.gym_env import GridMazeEnv
from dyna_robot.worlds.robot import RobotMaze
from dyna_robot.worlds.robot_env import RobotMazeEnv

WORLDS = {"P = 1": lambda: GridWorld(), "P = 0.5": lambda: GridWorld(p=0.5),
          "a P per lane": lambda: GridWorldPerLane([0.5, 1.0])}


@pytest.mark.parametrize("world", WORLDS)
@pytest.mark.parametrize("action", [-1, 7, 4, 1.5])
def test_a_grid_action_outside_0_to_3_is_refused(world, action):
    w = WORLDS[world]()
    actions = np.array([0, action])
    with pytest.raises(ValueError, match=r"actions must be integers 0-3 \(UP, DOWN, RIGHT, LEFT\), "
                                         rf"got \[{actions[0]}, {action}\]"):
        w.step(np.arange(2), np.full(2, w.start_state), actions, np.random.default_rng(0))


def test_a_grid_state_outside_the_maze_is_refused():
    w = GridWorld()
    with pytest.raises(ValueError, match=rf"states must be integers 0..{w.n_states - 1}"):
        w.step(np.arange(1), np.array([w.n_states]), np.array([0]), np.random.default_rng(0))


def test_the_checked_grid_step_moves_as_the_transition_table_says():
    """Every (state, action) of the deterministic world, as one batch: the checked step's
    flat look-up is the table's 2-D one (a wrong flattening moves the robot elsewhere)."""
    w = GridWorld(bump_reward=-1.0)
    states = np.repeat(np.arange(w.n_states), 4)
    actions = np.tile(np.arange(4), w.n_states)
    nxt, reward, done = w.step(np.arange(len(states)), states, actions, np.random.default_rng(0))
    np.testing.assert_array_equal(nxt, w.next_state[states, actions])
    np.testing.assert_array_equal(reward, w.reward[states, actions])
    np.testing.assert_array_equal(done, nxt == w.goal_state)
    rows, cols = np.divmod(states, w.maze.shape[1])
    moved = nxt != states
    target = (rows + MOVES[actions, 0]) * w.maze.shape[1] + cols + MOVES[actions, 1]
    np.testing.assert_array_equal(nxt[moved], target[moved])  # a move is one cell that way


@pytest.mark.parametrize("args, message", [
    ((math.nan, 1.5), "place: x must be a finite number, got nan"),
    ((1.5, math.inf), "place: y must be a finite number, got inf"),
    ((1.5, 1.5, -math.inf, 0.0), "place: vx must be a finite number, got -inf"),
    ((1.5, 1.5, 0.0, math.nan), "place: vy must be a finite number, got nan"),
    ((-5, -5), r"place: \(x, y\) = \(-5, -5\) is outside the maze"),
    ((1.5, 6.5), r"place: \(x, y\) = \(1.5, 6.5\) is outside the maze, whose inside is x in "
                 r"\[0, 9\], y in \[0, 6\]"),
])
def test_a_robot_placed_outside_the_maze_or_not_finitely_is_refused(args, message):
    maze = RobotMaze()
    maze.reset()
    before = maze.state()
    with pytest.raises(ValueError, match=message):
        maze.place(*args)
    np.testing.assert_array_equal(maze.state(), before)  # refused before anything moved
    maze.place(8.5, 5.5, 0.1, -0.1)
    np.testing.assert_allclose(maze.state(), [8.5, 5.5, 0.1, -0.1])


@pytest.mark.parametrize("net, rate", [("actor", "actor_lr"), ("critic", "critic_lr")])
def test_a_diverging_actor_or_critic_raises_non_finite_error_naming_the_rate(net, rate):
    """``actor_lr=1e308`` used to end in the world's "the action is not finite"."""
    config = DreamerConfig(hidden=16, layers=1, reward_bins=41, **{rate: 1e308})
    generator = torch.Generator().manual_seed(0)
    behaviour = ActorCritic(8, 2, config, generator)
    features = torch.randn(6, 4, 8, generator=generator, requires_grad=True)
    _, log_prob = behaviour.actor.sample(features[:-1], generator)
    rewards, continues = 0.1 * features[1:].sum(-1), torch.ones(5, 4)
    with pytest.raises(NonFiniteError, match=rf"the {net}'s weights are not finite after "
                                             rf"actor-critic update 1: the {net} diverged; lower "
                                             rf"{rate} \(now 1e\+308\) or actor_grad_clip"):
        behaviour.update(features, log_prob, rewards, continues)


def test_an_actor_critic_at_its_own_rates_updates():
    config = DreamerConfig(hidden=16, layers=1, reward_bins=41)
    generator = torch.Generator().manual_seed(0)
    behaviour = ActorCritic(8, 2, config, generator)
    features = torch.randn(6, 4, 8, generator=generator, requires_grad=True)
    _, log_prob = behaviour.actor.sample(features[:-1], generator)
    metrics = behaviour.update(features, log_prob, 0.1 * features[1:].sum(-1), torch.ones(5, 4))
    assert behaviour.updates == 1 and math.isfinite(metrics["actor_loss"])


@pytest.mark.slow
def test_dreamer_with_actor_lr_1e308_stops_with_non_finite_error():
    import tempfile

    from dyna_robot.dreamer import train

    tiny = dict(deter=32, stoch=4, classes=4, hidden=32, layers=1, cnn_depth=4, image_size=16,
                batch_size=4, seq_len=8, horizon=5, imagine_starts=16, reward_bins=41,
                init_steps=10, total_steps=100, max_episode_steps=50, eval_every=1000,
                eval_episodes=1, checkpoint_every=0)
    with tempfile.TemporaryDirectory() as out, pytest.raises(
            NonFiniteError, match=r"the actor's weights are not finite .*lower actor_lr "
                                  r"\(now 1e\+308\).* at real step \d+ \(seed 0\)"):
        train(DreamerConfig(**tiny, actor_lr=1e308), seed=0, out_dir=out, progress=False)


@pytest.mark.parametrize("make", [
    lambda: RobotMazeEnv(render_mode="human"), lambda: GridMazeEnv(render_mode="human"),
    lambda: gym.make("DynaRobot/GridMaze-v0", render_mode="human"),
])
@pytest.mark.filterwarnings("ignore:.*initialised with render_mode='human'")
def test_render_mode_human_is_refused_at_construction(make):
    """The environments draw no window of their own (their pictures are "rgb_array"
    frames, or "ansi" text): "human" is refused when one is made, not on its first step."""
    with pytest.raises(ValueError, match="render_mode must be one of"):
        make()


@pytest.mark.filterwarnings("ignore:.*HumanRendering wrapper")
def test_gym_make_with_render_mode_human_is_gymnasiums_window_over_the_frames():
    """``gym.make(id, render_mode="human")`` of a robot task is Gymnasium's own
    ``HumanRendering`` over its "rgb_array" frames: a window where pygame is installed,
    and Gymnasium's error naming pygame where it is not."""
    from gymnasium.wrappers import HumanRendering

    env = gym.make("DynaRobot/Robot-v0", render_mode="human")
    assert isinstance(env, HumanRendering) and env.unwrapped.render_mode == "rgb_array"
    try:
        import pygame  # noqa: F401
    except ImportError:
        with pytest.raises(gym.error.DependencyNotInstalled, match="pygame"):
            env.reset(seed=0)
    env.close()
