"""Bad values refused where they are given: world and config settings that are
not finite or out of range, actions that are not finite, maps that are not text, the
Dreamer NaN guard at the latent logits, the cached distance field of smooth shaping, and
property-based tests (Hypothesis) that random text and random numbers either work or raise
``ValueError``, never another exception."""

import math
from dataclasses import MISSING, fields
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dyna_robot.dreamer import DreamerConfig, train
from dyna_robot.dreamer.dyna_parts import ACT_DIM
from dyna_robot.dreamer.replay import as_tensors, random_replay
from dyna_robot.dreamer.rssm import RSSM
from dyna_robot.dreamer.world_model import RSSMWorldModel
from dyna_robot.errors import NonFiniteError
from dyna_robot.mbpo.config import MBPOConfig
from dyna_robot.mbpo.run import QUICK as MBPO_QUICK
from dyna_robot.mpc.config import MPCConfig
from dyna_robot.mpc.run import QUICK as MPC_QUICK
from dyna_robot.dreamer.run import QUICK as DREAMER_QUICK
from dyna_robot.robot.config import EnsembleConfig, RobotRunConfig
from dyna_robot.worlds.grid import GridWorld
from dyna_robot.worlds.gym_env import GridMazeEnv
from dyna_robot.worlds.maze import Maze, continuous_distances, dyna_maze, parse_maze
from dyna_robot.worlds.robot import RobotMaze, smooth_distance_field
from dyna_robot.worlds.robot_env import RobotMazeEnv
from dyna_robot.worlds.robot_grid import RobotGridWorld

torch.set_num_threads(1)

NAN, INF = float("nan"), float("inf")
CONFIGS = (RobotRunConfig, EnsembleConfig, MBPOConfig, MPCConfig, DreamerConfig)
# the same examples every run (a failure reproduces), and no example database written
# into the repository
FAST = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])


def refused(make, *words):
    """``make()`` raises ValueError whose message holds every one of ``words``."""
    with pytest.raises(ValueError) as caught:
        make()
    for word in words:
        assert word in str(caught.value), (word, str(caught.value))
    return str(caught.value)


# -- 1. the worlds' numbers ------------------------------------------------------------------

WORLD_NUMBERS = [  # (world, argument, message name): every numeric constructor argument
    (GridWorld, "p", "P"), (GridWorld, "goal_reward", "goal_reward"),
    (GridWorld, "bump_reward", "bump_reward"),
    (RobotMaze, "p", "P"), (RobotMaze, "action_noise", "action_noise"),
    (RobotMaze, "top_speed", "top_speed"), (RobotMaze, "goal_reward", "goal_reward"),
    (RobotMaze, "bump_reward", "bump_reward"), (RobotMaze, "gamma", "gamma"),
    (RobotMaze, "substeps", "substeps"), (RobotMaze, "seed", "seed"),
    (RobotMazeEnv, "size", "size"), (RobotMazeEnv, "render_size", "render_size"),
    (RobotMazeEnv, "min_robot_pixels", "min_robot_pixels"), (RobotMazeEnv, "width", "width"),
    (RobotMazeEnv, "action_noise", "action_noise"), (RobotMazeEnv, "gamma", "gamma"),
    (RobotGridWorld, "n_lanes", "n_lanes"), (RobotGridWorld, "seed", "seed"),
    (RobotGridWorld, "goal_reward", "goal_reward"), (RobotGridWorld, "bump_reward", "bump_reward"),
    (RobotGridWorld, "p", "P"), (GridMazeEnv, "p", "P"), (GridMazeEnv, "goal_reward", "goal_reward"),
]


def build(world, **kwargs):
    if world is RobotGridWorld:
        kwargs.setdefault("n_lanes", 1)
    return world(**kwargs)


@pytest.mark.parametrize("world, argument, name", WORLD_NUMBERS)
@pytest.mark.parametrize("value", [NAN, INF, -INF])
def test_every_numeric_world_argument_refuses_non_finite_values(world, argument, name, value):
    """RobotMaze(action_noise=nan), GridWorld(goal_reward=nan), RobotMaze(gamma=nan,
    shaping=True), ...: a ValueError naming the argument and the value, saying what is allowed."""
    extra = {"shaping": True} if argument == "gamma" else {}
    refused(lambda: build(world, **{argument: value}, **extra), name, repr(value), "must be")


@pytest.mark.parametrize("world, kwargs, words", [
    (RobotMaze, dict(p=1.5), ("P", "1.5", "[0, 1]")),
    (RobotMaze, dict(p=True), ("P", "True", "bool")),
    (RobotMaze, dict(action_noise=-0.1), ("action_noise", "-0.1", ">= 0")),
    (RobotMaze, dict(top_speed=0.0), ("top_speed", "(0, 1]")),
    (RobotMaze, dict(gamma=1.5, shaping=True), ("gamma", "1.5", "[0, 1]")),
    (RobotMaze, dict(substeps=2.5), ("substeps", "2.5", "integer")),
    (RobotMaze, dict(seed=-1), ("seed", "-1", ">= 0")),
    (RobotMaze, dict(shaping="smoth"), ("shaping", "'smoth'", "'smooth'", "'cell'")),
    (RobotMaze, dict(shaping=1), ("shaping", "got 1")),
    (RobotMaze, dict(maze="S.G\n"), ("maze", "parse_maze")),
    (GridWorld, dict(bump_reward="-1"), ("bump_reward", "'-1'", "finite number")),
    (RobotMazeEnv, dict(size=16.0), ("size", "16.0", "integer >= 8")),
    (RobotMazeEnv, dict(render_size=7), ("render_size", "7", ">= 8")),
    (RobotMazeEnv, dict(min_robot_pixels=-1.0), ("min_robot_pixels", ">= 0")),
    (RobotMazeEnv, dict(observation="rgb"), ("observation", "'rgb'", "'state'", "'pixels'")),
    (RobotMazeEnv, dict(width=7), ("width", "7", ">= 8")),
    (RobotMazeEnv, dict(robot_colour="green"), ("robot_colour", "'green'", "'blue'", "'red'")),
    (RobotGridWorld, dict(n_lanes=0), ("n_lanes", "0", ">= 1")),
    (RobotGridWorld, dict(n_lanes=2.0), ("n_lanes", "2.0", "integer")),
])
def test_out_of_range_world_arguments_are_refused_saying_what_is_allowed(world, kwargs, words):
    refused(lambda: build(world, **kwargs), *words)


def test_good_world_arguments_still_work_and_give_finite_rewards():
    world = RobotMaze(p=0.8, action_noise=0.1, bump_reward=-0.5, shaping=True, gamma=0.9,
                      substeps=np.int64(3), seed=np.int64(2))
    _, reward, _, _ = world.step((1.0, 0.0))
    assert math.isfinite(reward) and world.p == 0.8 and world.substeps == 3
    grid = GridWorld(p=np.float64(0.5), goal_reward=2, bump_reward=-1)
    assert grid.goal_reward == 2.0 and np.isfinite(grid.reward).all()
    assert RobotGridWorld(2, seed=1, p=0.9).p == 0.9


# -- 2. actions that are not finite ------------------------------------------------------------

@pytest.mark.parametrize("action, words", [
    ([NAN, 0.0], ("not finite", "nan")), ([0.0, INF], ("not finite", "inf")),
    ([-INF, 1.0], ("not finite", "-inf")), ([1.0, 0.0, 0.0], ("2 numbers", "(3,)")),
    ([], ("2 numbers", "(0,)")), ("up", ("2 numbers", "'up'")),
])
def test_an_action_that_is_not_2_finite_numbers_is_refused_saying_so(action, words):
    """RobotMazeEnv().step([nan, 0]) used to fail on 'cannot convert float NaN to integer'."""
    env = RobotMazeEnv()
    env.reset(seed=0)
    before = env.world.state()
    refused(lambda: env.step(action), *words)
    assert np.array_equal(env.world.state(), before)  # the refused step moved nothing
    obs, reward, *_ = env.step(np.array([[0.5, 0.0]], dtype=np.float32))  # (1, 2) still works
    assert np.isfinite(obs).all() and math.isfinite(reward)


# -- 3. maps that are not text ------------------------------------------------------------------

@pytest.mark.parametrize("data", [b"S.G", bytearray(b"S.G"), Path("mazes/big.txt"), 3.0, None])
def test_a_map_that_is_not_text_says_a_map_is_text_and_how_to_read_a_file(data):
    """parse_maze(b"S.G") used to say, backwards, that a bytes-like object was required."""
    with pytest.raises(TypeError) as caught:
        parse_maze(data)
    message = str(caught.value)
    assert "a maze map is text" in message and type(data).__name__ in message
    assert "read_text()" in message or "decode()" in message
    if isinstance(data, Path):
        assert "mazes/big.txt" in message


@pytest.mark.parametrize("text", ["mazes/big.txt", "big.txt", "/tmp/maze", "C:\\mazes\\m", " maze.map\n"])
def test_a_file_path_given_as_a_map_says_that_it_looks_like_a_path(text):
    """It used to say only "unknown character '/'"."""
    refused(lambda: parse_maze(text), "looks like a file path", "read_text()",
            f"parse_maze(Path({text.strip()!r}).read_text())")


def test_an_existing_file_name_given_as_a_map_is_recognised(tmp_path, monkeypatch):
    (tmp_path / "corridor").write_text("S.G\n")
    monkeypatch.chdir(tmp_path)
    refused(lambda: parse_maze("corridor"), "looks like a file path",
            "parse_maze(Path('corridor').read_text())")
    assert parse_maze(Path("corridor").read_text()).shape == (1, 3)  # what the message says works


def test_maps_are_not_mistaken_for_paths():
    assert parse_maze("S.G").shape == (1, 3)  # ends in ".G", not a file ending
    refused(lambda: parse_maze("S./\n..G\n"), "unknown character '/' at row 0, column 2")
    refused(lambda: RobotMazeEnv(maze_map="mazes/big.txt"), "looks like a file path")


# -- 4. configs: every field checked when the config is made -------------------------------------

def test_every_config_field_has_a_rule():
    """A field without a rule would go unchecked: each config's RULES name all its fields."""
    for cls in CONFIGS:
        assert set(cls.RULES) == {f.name for f in fields(cls)}, cls.__name__


def test_the_default_and_quick_configs_pass_their_rules():
    for cls in CONFIGS:
        cls()
    MBPOConfig(**MBPO_QUICK), MPCConfig(**MPC_QUICK), DreamerConfig(**DREAMER_QUICK)
    DreamerConfig.paper_like(device="cuda:0", threads=None)
    config = MBPOConfig(maze_map="S.G\n", shaping=False, max_disagreement=0.5, target_entropy=-1.0,
                        model_max_epochs=None, device="cuda", extra={"experiment": "x"})
    assert MBPOConfig.from_dict(config.to_dict()) == config


def numeric_fields(cls):
    """Fields whose value is a number (int or float default, or an optional number)."""
    optional_numbers = {"threads", "model_max_epochs", "max_disagreement", "target_entropy"}
    for f in fields(cls):
        default = f.default if f.default is not MISSING else None
        number = isinstance(default, (int, float)) and not isinstance(default, bool)
        if number or f.name in optional_numbers:
            yield f.name


@pytest.mark.parametrize("cls", CONFIGS)
@pytest.mark.parametrize("value", [NAN, INF, -INF])
def test_every_numeric_config_field_refuses_non_finite_values_when_made(cls, value):
    names = list(numeric_fields(cls))
    assert len(names) >= 10  # the test is not vacuous
    for name in names:
        refused(lambda: cls(**{name: value}), name, repr(value), "must be")


@pytest.mark.parametrize("cls", CONFIGS)
def test_every_choice_and_flag_field_lists_what_is_allowed(cls):
    for f in fields(cls):
        if isinstance(f.default, bool):
            refused(lambda: cls(**{f.name: "yes"}), f.name, "'yes'", "False, True")
        elif isinstance(f.default, str) and f.name != "device":
            refused(lambda: cls(**{f.name: "nonsense"}), f.name, "'nonsense'",
                    "one of", repr(f.default))


LEARNING_RATES = {EnsembleConfig: ["model_lr"], MBPOConfig: ["model_lr", "sac_lr"],
                  MPCConfig: ["model_lr", "value_lr"],
                  DreamerConfig: ["model_lr", "actor_lr", "critic_lr"]}


@pytest.mark.parametrize("cls", list(LEARNING_RATES))
@pytest.mark.parametrize("value", [0.0, -1e-3, NAN, "3e-4"])
def test_learning_rates_must_be_finite_and_positive(cls, value):
    for name in LEARNING_RATES[cls]:
        refused(lambda: cls(**{name: value}), name, "learning rate", "> 0", repr(value))


@pytest.mark.parametrize("cls, kwargs, words", [
    (MBPOConfig, dict(shaping="smoth"), ("shaping", "'smoth'", "'smooth'")),
    (MBPOConfig, dict(p=1.5), ("p", "1.5", "[0, 1]")),
    (MBPOConfig, dict(maze_map="S..\n...\n"), ("maze_map", "exactly one goal G")),
    (MBPOConfig, dict(maze_map=b"S.G"), ("maze_map", "bytes", "read_text()")),
    (MBPOConfig, dict(maze_map="mazes/big.txt"), ("maze_map", "looks like a file path")),
    (MBPOConfig, dict(action_noise=-0.1), ("action_noise", "-0.1", ">= 0")),
    (MBPOConfig, dict(total_steps=6000.0), ("total_steps", "6000.0", "integer")),
    (MBPOConfig, dict(updates_per_step=-1), ("updates_per_step", ">= 0")),
    (MBPOConfig, dict(world_model="ens"), ("world_model", "'ensemble'", "'simulator'")),
    (MBPOConfig, dict(tau=0.0), ("tau", "(0, 1]")),
    (MBPOConfig, dict(init_alpha=0.0), ("init_alpha", "> 0")),
    (MBPOConfig, dict(rollout_min_epoch=5, rollout_max_epoch=4), ("rollout_min_epoch", "rollout_max_epoch")),
    (MBPOConfig, dict(real_ratio=1.5), ("real_ratio", "[0, 1]")),
    (EnsembleConfig, dict(holdout_ratio=1.0), ("holdout_ratio", "[0, 1)")),
    (EnsembleConfig, dict(n_elites=8), ("n_elites", "ensemble_size")),
    (RobotRunConfig, dict(device="gpu"), ("device", "'gpu'", "'cpu'", "'cuda'")),
    (RobotRunConfig, dict(threads=0), ("threads", "None or an integer >= 1")),
    (RobotRunConfig, dict(extra=None), ("extra", "dict")),
    (RobotRunConfig, dict(checkpoint_every=True), ("checkpoint_every", "bool")),
    (MPCConfig, dict(planner="cme"), ("planner", "'cem'", "'random'")),
    (MPCConfig, dict(candidates=1), ("candidates", ">= 2")),
    (MPCConfig, dict(cem_elite_fraction=0.0), ("cem_elite_fraction", "(0, 1]")),
    (DreamerConfig, dict(reward_bins=1), ("reward_bins", ">= 2")),
    (DreamerConfig, dict(min_std=0.5, max_std=0.2), ("min_std", "max_std")),
    (DreamerConfig, dict(observation="pixels", image_size=24), ("image_size", "power of 2")),
    (DreamerConfig, dict(frame="round"), ("frame", "'round'", "'square'", "'fit'")),
    (DreamerConfig, dict(robot_colour="green"), ("robot_colour", "'green'", "'red'")),
    (DreamerConfig, dict(observation="pixels", frame="fit", maze_map="S.\n..\n.G\n"),
     ("frame='fit'", "32 * 2 / 3", "multiple of 8")),
])
def test_bad_config_values_are_refused_when_the_config_is_made(cls, kwargs, words):
    """MBPOConfig(shaping="smoth") and friends used to pass until training started."""
    refused(lambda: cls(**kwargs), *words)


# -- 5. Dreamer's NaN guard at the latent logits ---------------------------------------------------

TINY = dict(deter=32, stoch=4, classes=4, hidden=32, layers=1, cnn_depth=4, image_size=16,
            batch_size=4, seq_len=8, horizon=5, imagine_starts=16, reward_bins=41,
            init_steps=10, total_steps=100, max_episode_steps=50, eval_every=1000,
            eval_episodes=1, checkpoint_every=0)


@pytest.mark.parametrize("latent, pattern", [
    ("categorical", r"RSSM's (posterior|prior) logits are not finite .*weights diverged after its "
                    r"update \d+ \(whose losses were: model_loss .*lower model_lr \(now 1e\+06\).* "
                    r"at real step \d+ \(seed 0\)"),
    ("gaussian", r"not finite.*the world model diverged \(lower model_lr, now 1e\+06\) "
                 r"at real step \d+ \(seed 0\)"),
])
def test_a_diverging_world_model_raises_non_finite_error_not_a_multinomial_error(tmp_path, latent, pattern):
    """DreamerConfig(model_lr=1e6) used to die in torch.multinomial ("probability tensor
    contains either inf, nan or element < 0")."""
    config = DreamerConfig(**TINY, model_lr=1e6, latent=latent)
    with pytest.raises(NonFiniteError, match=pattern):
        train(config, seed=0, out_dir=tmp_path, progress=False)


def test_non_finite_logits_raise_non_finite_error_in_the_rssm():
    rssm = RSSM(ACT_DIM, 6, deter=8, stoch=3, classes=4, hidden=16,
                generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        rssm.post_net[-1].bias.fill_(NAN)
    feature = rssm.initial((2,))
    with pytest.raises(NonFiniteError, match="posterior logits are not finite"):
        rssm.obs_step(feature, torch.zeros(2, ACT_DIM), torch.zeros(2, 6), torch.Generator())
    rssm.img_step(feature, torch.zeros(2, ACT_DIM), torch.Generator())  # the prior is fine


def test_a_non_finite_world_model_loss_names_the_term():
    config = DreamerConfig(**TINY)
    model = RSSMWorldModel(config, ACT_DIM, torch.Generator().manual_seed(0))
    replay = random_replay(config, 40, np.random.SeedSequence(0))
    batch = as_tensors(replay.sample(config.batch_size, config.seq_len, np.random.default_rng(0)), "cpu")
    with torch.no_grad():
        model.decoder[-1].bias.fill_(NAN)
    with pytest.raises(NonFiniteError, match=r"loss is nan in its update 1 \(not finite: recon_loss;"):
        model.train_step(batch, torch.Generator().manual_seed(0))


# -- 6. the smooth-shaping distance field is computed once per map ---------------------------------

def test_a_second_world_on_the_same_map_reuses_the_smooth_distance_field():
    """evaluate() builds a fresh world at every evaluation: the field (35 s on a 200 x 200
    map) must come from the cache, identical and read-only."""
    text = "S....#....\n.##..#.##.\n.#.......G\n"  # a map no other test uses
    maze = parse_maze(text)
    before = smooth_distance_field.cache_info()
    first = RobotMaze(maze, shaping="smooth")
    middle = smooth_distance_field.cache_info()
    second = RobotMazeEnv(maze_map=text, shaping="smooth").world
    after = smooth_distance_field.cache_info()
    assert middle.misses == before.misses + 1
    assert after.hits == middle.hits + 1 and after.misses == middle.misses
    assert second._fine is first._fine
    np.testing.assert_array_equal(second._fine, continuous_distances(maze, maze.goal))
    with pytest.raises(ValueError):  # read-only: no world can change another's field
        second._fine[0, 0] = 0.0
    # the worlds behave as one
    for world in (first, second):
        world.reset(seed=0)
    steps = [(first.step((1.0, 0.2))[1], second.step((1.0, 0.2))[1]) for _ in range(5)]
    assert all(a == b for a, b in steps)


def test_config_built_environments_share_the_cached_field():
    config = RobotRunConfig(maze_map="S...\n.#..\n...G\n", shaping="smooth")
    config.make_env()
    hits = smooth_distance_field.cache_info().hits
    config.make_env()
    assert smooth_distance_field.cache_info().hits == hits + 1


# -- 7. property-based: random text and random numbers work or raise ValueError ----------------------

MAP_TEXT = st.one_of(st.text(max_size=60), st.text(alphabet="SG#X. \n\t/", max_size=40),
                     st.lists(st.text(alphabet="SG#.", min_size=3, max_size=3), min_size=1,
                              max_size=4).map("\n".join))
ANY_FLOAT = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                      st.sampled_from([NAN, INF, -INF, 1e308, -1e308, -1.0, 0.0, 1.0, 0.5, 5e-324]))


@FAST
@given(MAP_TEXT)
def test_random_text_parses_or_raises_value_error(text):
    try:
        maze = parse_maze(text)
    except ValueError:
        return
    assert isinstance(maze, Maze)
    assert parse_maze(maze.to_text()).to_text() == maze.to_text()


WORLD_ARGUMENTS = [(world, argument) for world, argument, _ in WORLD_NUMBERS
                   if argument not in ("size", "render_size", "n_lanes")]  # large ints cost memory


@FAST
@given(st.sampled_from(WORLD_ARGUMENTS), ANY_FLOAT)
def test_random_numbers_make_a_working_world_or_raise_value_error(world_argument, value):
    world, argument = world_argument
    extra = {"shaping": True} if world in (RobotMaze, RobotMazeEnv) else {}
    try:
        made = build(world, **{argument: value}, **extra)
    except ValueError:
        return
    # it works: a step gives a finite reward
    if isinstance(made, RobotMaze):
        assert math.isfinite(made.step((1.0, 0.0))[1])
    elif isinstance(made, RobotMazeEnv):
        made.reset(seed=0)
        assert math.isfinite(made.step(np.array([1.0, 0.0]))[1])
    elif isinstance(made, GridWorld):
        assert np.isfinite(made.reward).all()


CONFIG_FIELDS = [(cls, name) for cls in CONFIGS for name in numeric_fields(cls)]


@FAST
@given(st.sampled_from(CONFIG_FIELDS),
       st.one_of(ANY_FLOAT, st.integers(min_value=-10**20, max_value=10**20)))
def test_random_numbers_make_a_config_or_raise_value_error(cls_field, value):
    cls, name = cls_field
    try:
        config = cls(**{name: value})
    except ValueError:
        return
    stored = getattr(config, name)
    assert isinstance(stored, (int, float)) and math.isfinite(stored)
    assert cls.from_dict(config.to_dict()) == config
