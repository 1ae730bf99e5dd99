"""The settings every robot agent shares: the run, the world, evaluation and saving
(``RobotRunConfig``), and the learned ensemble world model that MBPO and MPC share
(``EnsembleConfig``). ``mbpo.config``, ``mpc.config`` and ``dreamer.config`` add each
agent's own settings on top, so a setting of the world is written, checked and
documented once.

Each field names the paper's value and ours where they differ; a difference carries
``DEVIATION:`` and a line in the deviations table (``figures/DEVIATIONS.md``).
"""

from __future__ import annotations

import ast
import inspect
import re
import textwrap
from dataclasses import MISSING, asdict, dataclass, field, fields, is_dataclass
from typing import Callable, ClassVar

import numpy as np

from ..worlds.validation import choice, integer, number, probability
from ..worlds.maze import dyna_maze, parse_maze, start_cells
from ..worlds.registration import MAX_EPISODE_STEPS
from ..worlds.robot import SHAPINGS
from ..worlds.robot_env import STARTS, RobotMazeEnv
from .terminations import check_termination, is_recorded, recorded_name

# -- the rules of the settings: each checks (name, value) and raises a ValueError that
# names the setting, the value and what is allowed (named so that no field hides them
# inside a config's class body) ---------------------------------------------------------


def count(minimum: int):
    """An integer >= ``minimum`` (not a float such as 5.0: a count is exact)."""
    return lambda name, value: integer(name, value, minimum)


def real(low: float | None = None, high: float | None = None, **bounds):
    """A finite number within the bounds (``number``'s)."""
    return lambda name, value: number(name, value, low, high, **bounds)


def fraction(name: str, value) -> None:
    """A finite number in [0, 1] (a discount, a mix, a share)."""
    number(name, value, 0.0, 1.0)


def learning_rate(name: str, value) -> None:
    """A step size: finite and > 0."""
    number(name, value, low=0.0, low_open=True,
           what="is a learning rate and must be a finite number > 0")


def probability_of(what: str):
    return lambda name, value: probability(name, value, what)


def one_of(allowed: tuple):
    return lambda name, value: choice(name, value, allowed)


def optional(rule):
    """None, or a value that passes ``rule``."""
    def check(name, value):
        if value is not None:
            try:
                rule(name, value)
            except ValueError as error:
                raise ValueError(str(error).replace("must be ", "must be None or ", 1)) from None
    return check


def flag(name: str, value) -> None:
    choice(name, value, (False, True))


def text_map(name: str, value) -> None:
    """None, or a text map that ``parse_maze`` reads (the world would refuse it later)."""
    if value is None:
        return
    if not isinstance(value, str):
        raise ValueError(f"{name} must be None or a text map (a str), got {type(value).__name__}; "
                         "to use a map file, pass Path(name).read_text()")
    try:
        parse_maze(value)
    except ValueError as error:
        raise ValueError(f"{name}: {error}") from None


DEVICE = re.compile(r"cpu|mps|cuda(:\d+)?")


def torch_device(name: str, value) -> None:
    if not (isinstance(value, str) and DEVICE.fullmatch(value)):
        raise ValueError(f"{name} must be a torch device: 'cpu', 'cuda', 'cuda:N' or 'mps', got {value!r}")


def env_name(name: str, value) -> None:
    """A registered Gymnasium id (the package's ``DynaRobot/...`` ones included)."""
    import gymnasium as gym

    from .. import worlds  # noqa: F401  (registers the package's ids)

    if not isinstance(value, str) or value not in gym.registry:
        close = [k for k in gym.registry if isinstance(value, str) and value.split("-")[0].lower() in k.lower()][:5]
        raise ValueError(f"{name} must be a registered Gymnasium id, got {value!r}"
                         + (f" (similar: {', '.join(close)})" if close else ""))


def keywords(name: str, value) -> None:
    if not isinstance(value, dict):
        raise ValueError(f"{name} must be a dict of keyword arguments, got {type(value).__name__}")


def notes(name: str, value) -> None:
    if not isinstance(value, dict):
        raise ValueError(f"{name} must be a dict of notes, got {type(value).__name__}")


# DEVIATION (our choice): a Gymnasium id registered without a time limit gets the
# maze's; the evaluation loops need a bound, and the task names none
UNLIMITED_TASK_LIMIT = MAX_EPISODE_STEPS


def task_time_limit(env_id: str | None, env_kwargs: dict) -> int:
    """The trial length a task gives itself: the maze's 200, or the time limit that
    ``gymnasium.make(env_id, **env_kwargs)`` wraps the env in (read from the registry,
    without making the env)."""
    if env_id is None:
        return MAX_EPISODE_STEPS
    limit = env_kwargs.get("max_episode_steps")
    if limit is None:
        import gymnasium as gym

        limit = gym.spec(env_id).max_episode_steps
    return UNLIMITED_TASK_LIMIT if limit is None else int(limit)


def field_docs(cls) -> dict[str, str]:
    """Each setting's docstring (the string under its field in the class body, of
    ``cls`` and the configs it extends), read from the source: Python keeps no
    attribute docstrings at run time. Empty where the source cannot be read."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not is_dataclass(klass):
            continue
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
        except (OSError, TypeError, SyntaxError):
            continue
        body = tree.body[0].body
        for node, after in zip(body, body[1:]):
            if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                    and isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant)
                    and isinstance(after.value.value, str)):
                docs[node.target.id] = inspect.cleandoc(after.value.value)
    return docs


def settings_in_help(cls):
    """Class decorator (above ``@dataclass``): append every setting, its default and its
    docstring to the class docstring, so ``help(MBPOConfig)`` shows them."""
    docs = field_docs(cls)
    lines = []
    for f in fields(cls):
        default = (f.default_factory() if f.default is MISSING and f.default_factory is not MISSING
                   else f.default)
        lines.append(f"{f.name} = {default!r}")
        lines += ["    " + line if line else "" for line in docs.get(f.name, "").splitlines()]
    cls.__doc__ = (inspect.cleandoc(cls.__doc__ or "") + "\n\nSettings (defaults)\n"
                   "-------------------\n" + "\n".join(lines))
    return cls


@dataclass
class RobotRunConfig:
    # the run module (``train``, ``build``) of the agent these settings are for; the
    # multi-seed runner finds the agent from it
    RUN_MODULE: ClassVar[str] = ""

    # -- the run ------------------------------------------------------------------------
    total_steps: int = 6000
    """Real environment steps. Paper: 100k-300k (MuJoCo). DEVIATION: 6000, the robot maze
    is solved in thousands of steps, and a run must fit the CPU budget."""
    init_steps: int = 500
    """Real steps with uniformly random actions before learning starts. Paper: 5000.
    DEVIATION: 500, a tenth, in proportion to the shorter run."""
    max_episode_steps: int | None = None
    """A trial, training or evaluation, is cut (truncated, not terminal: learners
    bootstrap from its last state) after this many steps. None: the task's own limit --
    200 for the robot maze (its Gymnasium ``TimeLimit``), and for ``env_id`` the limit
    ``gymnasium.make`` gives it (``env_kwargs["max_episode_steps"]``, else the id's
    registered one: Pendulum-v1 200, InvertedPendulum-v5 1000, Reacher-v5 50). Read
    when the config is made, so the config holds a number. Every trial also ends where
    the env itself truncates it, so a value above the env's limit does not lengthen
    its trials."""

    # -- the world ------------------------------------------------------------------------
    env_id: str | None = None
    """A registered Gymnasium environment to train on instead of the robot maze ("any
    Gymnasium env"), e.g. "Pendulum-v1"; its action space must be a ``Box``, rescaled
    to [-1, 1]. None: the robot maze of the settings below.

    The defaults are tuned for the robot maze and apply to ``env_id`` too where not
    given: ``total_steps`` 6000, ``init_steps`` 500, and for MBPO and SAC
    ``updates_per_step`` 10 (model-free SAC at G = 10 costs about ten times SB3's
    compute), ``init_alpha`` 0.1 (the maze's small rewards; SAC's reference 1.0) and
    ``sac_hidden`` 128 (the reference 256). ``MBPOConfig`` warns
    (``errors.MazeDefaultsWarning``) where ``env_id`` is set and all three of the
    latter are left at the maze's values; the benchmarks (``experiments/
    mbpo_benchmarks.py``) set them."""
    env_kwargs: dict = field(default_factory=dict)
    """Keyword arguments for ``gymnasium.make(env_id, ...)``."""
    termination: str | Callable = "auto"
    """The termination function of hypothetical branches (``robot.terminations``): "auto"
    (the robot maze's goal cell), "none" (Pendulum), "pole_angle" (InvertedPendulum),
    "maze_goal", or a function of one's own. A Gymnasium task must name it: the model
    predicts states, not endings. A named rule is checked against the env when the run
    is built ("pole_angle" on InvertedDoublePendulum-v5 is refused).

    A function is called as ``fn(next_obs)`` with a numpy float array of observations of
    any leading shape (..., obs_dim), also where an agent holds torch tensors, and
    returns one bool per observation (shape ...): True where that state ends the
    episode. For example, MountainCarContinuous-v0 ends at the flag::

        MBPOConfig(env_id="MountainCarContinuous-v0",
                   termination=lambda next_obs: next_obs[..., 0] >= 0.45)

    DEVIATION (our choice): the next observation only, not MBPO's ``(obs, act,
    next_obs)``; every rule of MBPO's ``static_fns`` and of Gymnasium's MuJoCo tasks
    reads the state reached alone. A function cannot be written to a file:
    ``to_dict`` (config.json) records it by name, "function module.qualname", and
    ``from_dict`` refuses that record unless the function is given again
    (``from_dict(values, termination=fn)``), which a resume must do. The multi-seed
    runner passes configs as JSON, so a function runs through ``train`` directly."""
    maze_map: str | None = None
    """A text map of the maze (``worlds.maze``); None: the report's Fig. 2 maze."""
    start: str = "fixed"
    """Where each trial starts (``RobotMazeEnv``): "fixed", the centre of S, as every trial
    of the report; or "random", the centre of a cell drawn uniformly at each reset from
    those that are neither obstacles nor G (from the world's seeded generator). DEVIATION
    (our choice, where the report is silent; the robot evaluation protocol): "random" makes
    the policy learn the whole maze, so a success rate is a rate, not one trial's 0 or 1.
    The robot maze only: a Gymnasium task (``env_id``) has its own start distribution."""
    shaping: bool | str = "smooth"
    """Potential-based shaping with the maze distance to G ("on the robot with
    shaping"). DEVIATION (our choice): "smooth", the distance from the exact position,
    not the robot's cell: with the cell's distance the shaped reward is a step function
    that the ensemble's smooth networks predict no better than its mean (measured: 10 %
    of its variance explained on random-action data, against 50 % for "smooth")."""
    shaping_gamma: float = 1.0
    """The discount inside the shaping term, ``shaping_gamma * phi(s') - phi(s)``.
    DEVIATION (our choice): 1.0, not SAC's 0.99. With 0.99 every step pays
    (1 - gamma) x distance for standing still and the optimal Q differs between moving and
    standing by about (1 - gamma) gamma^T: well under a percent of the goal reward, under
    the critic's noise; SAC learned the maze by 1700 steps and then lost it. Undiscounted,
    moving one cell closer pays +1 and standing 0; the undiscounted return of every
    trajectory changes only by phi(end) - phi(start), so the ranking of trials is kept."""
    action_noise: float = 0.1
    """Gaussian noise on the command. DEVIATION (our choice): with none, the world and the
    evaluation policy are deterministic and every evaluation trial is the same trial, so a
    "success rate" could only be 0 or 1."""
    p: float = 1.0
    """Probability that the command is applied as given (the report's P)."""
    gamma: float = 0.99
    """Discount of the learner's returns. Paper: 0.99."""

    # -- measuring and saving ------------------------------------------------------------------
    eval_every: int = 500
    """Real steps between evaluations (at the next trial boundary)."""
    eval_episodes: int = 10
    """Evaluation trials, with the policy's mean action, in a separate seeded copy of the
    world; their seeds come from the run's "evaluation" stream, the same at every
    evaluation of the run."""
    eval_starts: str = "train"
    """Where evaluation trials start: "train", as training trials do (``start``); or
    "spread", trial i at ``worlds.maze.spread_cells(maze, eval_episodes)[i]``, a fixed set
    of distinct cells spread over the maze, the same for every agent, seed and ``start``.
    DEVIATION (our choice, the robot evaluation protocol; the report evaluates nothing but
    trials from S). The robot maze only, and ``eval_episodes`` at most its cells that are
    neither obstacles nor G."""
    log_trials: bool = False
    """Write every evaluation's trials to ``trials.jsonl`` in the run folder: where each
    ended, how fast and how hard it pushed, how often it bumped, and the critic's values
    (``robot.trial_record``; the robot maze only). What a run keeps to explain a fall after
    success at the evaluation where it happens; it changes no number of the run."""
    checkpoint_every: int = 1000
    """Real steps between checkpoints (at the next trial boundary); 0: none."""
    stop_return: float | None = None
    """End the run early, before ``total_steps``, once ``stop_evaluations`` evaluations in
    a row reach this mean return (a benchmark's threshold). None: always run to
    ``total_steps``. DEVIATION (our choice, compute): steps to the threshold are those of
    the first of those evaluations, so they are unchanged; the curve ends there."""
    stop_evaluations: int = 3
    """Evaluations in a row at ``stop_return`` that end a run."""
    device: str = "cpu"
    """Torch device ("cpu" or "cuda")."""
    threads: int | None = 1
    """Torch threads (None: torch's default). One per run, so runs in parallel do not
    oversubscribe the cores."""
    extra: dict = field(default_factory=dict)
    """Free-form notes saved with the configuration (for example the experiment's name)."""

    # what each setting may be, checked when the config is made (a bad value
    # is refused at once, not when training reaches it); an agent's config adds its own
    RULES: ClassVar[dict] = {
        "total_steps": count(1), "init_steps": count(0),
        "max_episode_steps": optional(count(1)),
        "maze_map": text_map, "shaping": one_of(SHAPINGS), "shaping_gamma": fraction,
        "action_noise": real(low=0.0), "p": probability_of("the probability P"),
        "gamma": fraction, "eval_every": count(1), "eval_episodes": count(1),
        "checkpoint_every": count(0), "device": torch_device, "threads": optional(count(1)),
        "extra": notes, "env_id": optional(env_name), "env_kwargs": keywords,
        "termination": check_termination, "stop_return": optional(real()),
        "stop_evaluations": count(1), "start": one_of(STARTS),
        "eval_starts": one_of(("train", "spread")), "log_trials": flag}

    def __post_init__(self):
        for name, rule in self.RULES.items():
            rule(name, getattr(self, name))
        if self.max_episode_steps is None:
            self.max_episode_steps = task_time_limit(self.env_id, self.env_kwargs)
        # the start settings place the robot in maze cells: a Gymnasium task has none
        if self.env_id is not None:
            for name, value, default in (("start", self.start, "fixed"),
                                         ("eval_starts", self.eval_starts, "train"),
                                         ("log_trials", self.log_trials, False)):
                if value != default:
                    raise ValueError(f"{name}={value!r} places the robot maze's trials in its "
                                     f"cells; {self.env_id} starts its episodes by its own "
                                     f"reset: leave {name} at {default!r}")
        elif self.eval_starts == "spread":
            maze = parse_maze(self.maze_map) if self.maze_map is not None else dyna_maze()
            n_cells = len(start_cells(maze))
            if self.eval_episodes > n_cells:
                raise ValueError(f"eval_starts='spread' starts each of the eval_episodes "
                                 f"({self.eval_episodes}) trials at a cell of its own, but the "
                                 f"maze has only {n_cells} cells that are neither obstacles nor G")

    def solved(self, rows: list[dict]) -> bool:
        """The stop rule: the last ``stop_evaluations`` evaluations all reached
        ``stop_return`` (never, when it is None)."""
        last = rows[-self.stop_evaluations:]
        return (self.stop_return is not None and len(last) == self.stop_evaluations
                and all(r["eval_return"] >= self.stop_return for r in last))

    def env_settings(self) -> dict:
        """The world's keyword arguments for ``RobotMazeEnv`` (state observations)."""
        return dict(observation="state", maze_map=self.maze_map, shaping=self.shaping,
                    gamma=self.shaping_gamma, action_noise=self.action_noise, p=self.p,
                    start=self.start)

    def make_env(self):
        """The world of these settings as a Gymnasium env: the robot maze, or ``env_id``
        with its actions rescaled to [-1, 1] (the learners' tanh range)."""
        if self.env_id is None:
            return RobotMazeEnv(**self.env_settings())
        import gymnasium as gym

        env = gym.make(self.env_id, **self.env_kwargs)
        if not isinstance(env.action_space, gym.spaces.Box):
            raise ValueError(f"{self.env_id} has a {type(env.action_space).__name__} action "
                             "space; the robot agents need a Box (continuous actions)")
        if not (np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)):
            dtype = env.action_space.dtype
            env = gym.wrappers.RescaleAction(env, np.full(env.action_space.shape, -1, dtype),
                                             np.full(env.action_space.shape, 1, dtype))
        return env

    def dimensions(self) -> tuple[int, int]:
        """(observation size, action size) of the world, read from its spaces."""
        env = self.make_env()
        obs_dim, act_dim = int(np.prod(env.observation_space.shape)), int(np.prod(env.action_space.shape))
        env.close()
        return obs_dim, act_dim

    def to_dict(self) -> dict:
        """The settings as JSON-ready values; a termination function by its recorded name
        (``termination``'s docstring)."""
        values = asdict(self)
        if callable(self.termination):
            values["termination"] = recorded_name(self.termination)
        return values

    @classmethod
    def from_dict(cls, values: dict, **given):
        """The config of ``values`` (a ``to_dict``), with the settings in ``given``
        replacing theirs: a termination function recorded by name must be given again."""
        values = {**values, **given}
        known = {f.name for f in fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise ValueError(f"unknown {cls.__name__} settings: {sorted(unknown)}")
        return cls(**values)

    @classmethod
    def read_back(cls, values: dict) -> dict:
        """Saved settings as this version writes them (a setting added since takes its
        default, the behaviour the saved run had), to tell whether a saved run is this
        one; a recorded termination function stays its recorded name, which the run
        being compared records too."""
        recorded = values.get("termination")
        if not is_recorded(recorded):
            return cls.from_dict(values).to_dict()
        # any named rule stands in while the rest are read; the name is put back
        then = cls.from_dict(values, termination="none").to_dict()
        return {**then, "termination": recorded}


@dataclass
class EnsembleConfig(RobotRunConfig):
    """The run's settings and those of the learned world model of MBPO and MPC: a
    probabilistic ensemble refitted to the real buffer (``robot.world_models``)."""

    ensemble_size: int = 7
    """Members of the ensemble. Paper: 7."""
    n_elites: int = 5
    """Members answering predictions, best on held-out data. Paper: 5."""
    model_hidden: int = 200
    """Units per hidden layer. Paper: 200."""
    model_layers: int = 4
    """Hidden layers. Paper: 4."""
    model_lr: float = 1e-3
    """Adam step size of the model. Paper: 1e-3."""
    model_batch_size: int = 256
    """Model training batch. Paper: 256."""
    model_train_freq: int = 250
    """Real steps between model fits. Paper: 250."""
    holdout_ratio: float = 0.2
    """Share of the data held out for early stopping and elites (at most 5000). Paper: 0.2."""
    model_patience: int = 5
    """Epochs without a 1 % improvement before a fit stops. Paper: 5."""
    model_max_epochs: int | None = 40
    """Cap on epochs per fit. Paper: none (train to convergence). DEVIATION: 40, the first
    fits on few data would otherwise run long for little gain."""
    replay_size: int = 1_000_000
    """Capacity of the real buffer (never full here). Paper: 1e6."""

    RULES: ClassVar[dict] = {
        **RobotRunConfig.RULES, "ensemble_size": count(1), "n_elites": count(1),
        "model_hidden": count(1), "model_layers": count(1), "model_lr": learning_rate,
        "model_batch_size": count(1), "model_train_freq": count(1),
        # all held out would leave nothing to train on
        "holdout_ratio": real(0.0, 1.0, high_open=True), "model_patience": count(1),
        "model_max_epochs": optional(count(1)), "replay_size": count(1)}

    def __post_init__(self):
        super().__post_init__()
        if self.n_elites > self.ensemble_size:
            raise ValueError(f"n_elites ({self.n_elites}) cannot exceed ensemble_size ({self.ensemble_size})")
