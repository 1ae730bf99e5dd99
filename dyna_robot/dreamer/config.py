"""Every setting of a Dreamer run, in one place.

Each field names the paper's value -- DreamerV3 (Hafner et al. 2023, appendix, table of
hyperparameters) unless said otherwise, Dreamer v1 (Hafner et al. 2020) where V3 has no
counterpart -- and ours where the CPU budget of this package (2 cores, no GPU; a run must
fit in about an hour) forces a smaller one. Each difference is marked ``DEVIATION:`` and
listed in the deviations table (``figures/DEVIATIONS.md``). ``DreamerConfig.paper_like()``
gives the larger configuration meant for ``--device cuda``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..robot.config import RobotRunConfig, count, fraction, learning_rate, one_of, real
from ..worlds.maze import dyna_maze, parse_maze
from ..worlds.robot_env import ROBOT_COLOURS

OBSERVATIONS = ("state", "pixels")
LATENTS = ("categorical", "gaussian")
ACTOR_GRADIENTS = ("dynamics", "reinforce")
CRITIC_TARGETS = ("slow", "v3")
FRAMES = ("square", "fit")
# V3's behaviour settings: DreamerV3's behaviour learning where our defaults differ, its
# actor and critic step sizes and its critic, which bootstraps its own returns with the
# slow critic as a regulariser. The return normalisation (``return_decay``, percentiles
# 5-95) is V3's in both.
V3_BEHAVIOUR = {"actor_lr": 3e-5, "critic_lr": 3e-5, "critic_target": "v3"}


@dataclass
class DreamerConfig(RobotRunConfig):
    """Dreamer's settings, on top of the shared run, world and evaluation settings of
    ``robot.config.RobotRunConfig``, which it reads as MBPO does so that the agents can be
    compared step for step. Their paper values for Dreamer: ``total_steps`` V3 1e5-1e6
    (DMC), DEVIATION 6000 as MBPO here; ``init_steps`` (the replay's prefill) V3 1e4 DMC
    steps (v1: 5 episodes), DEVIATION 500 as MBPO here; ``gamma`` V3 0.997 (horizon 333),
    DEVIATION 0.99 as SAC and MBPO here, so the agents value the same trade-off between
    time and reward."""

    RUN_MODULE: ClassVar[str] = "dyna_robot.dreamer.run"

    # -- the run ------------------------------------------------------------------------
    observation: str = "state"
    """"pixels": the robot's top-down image (CNN encoder and decoder). "state": position
    and velocity (MLP encoder and decoder), far cheaper, and it tells "is the latent model
    right" apart from "is the image pipeline right"."""
    train_every: int = 1
    """Real steps per training update (world model, then behaviour). V3's replay ratio 512
    replayed steps per env step = one update of 16 x 64 per 2 env steps. DEVIATION: one
    update of 16 x 32 per real step (ratio 512), "about one update per env step" on the CPU."""

    # -- the pixel observation -------------------------------------------------------------
    image_size: int = 32
    """Side of the pixel observation (its height when ``frame="fit"``). V3: 64.
    DEVIATION: 32 on the CPU (an update costs about a quarter); ``paper_like`` uses 64."""
    frame: str = "square"
    """The pixel observation's shape. "square": ``image_size`` x ``image_size``, the maze
    centred with wall-coloured bands beside it (a third of the frame for the 6 x 9 maze).
    "fit" (the maze-aspect frame): ``image_size`` high and ``image_size * n_cols / n_rows``
    wide (48 x 32 for the 6 x 9 maze), the maze fills it. V3's frames are square (64 x 64).
    DEVIATION ("fit"): the maze's aspect, so that no pixel is spent on bands and the cells
    are 1.5 times as many pixels across at the same height."""
    robot_min_pixels: float = 3.0
    """The robot is drawn at least this many pixels across. At 32 px the maze's
    cells are 3.6 px and the robot's true 0.6-cell disc would be 2.1 px (square frame;
    5.3 px and 3.2 px in the "fit" frame). DEVIATION: drawn larger than it is physically;
    collisions use the physical size."""
    robot_colour: str = "blue"
    """The robot's colour in the pixel observation: "blue" (30, 90, 200) or "red"
    (230, 20, 20) (saturated, far from the maze's greys and green, so it costs
    the decoder more squared error to leave it out). Not a setting of V3 (its tasks draw
    their own scenes)."""

    # -- the world model (RSSM) ---------------------------------------------------------------
    latent: str = "categorical"
    """"categorical": V3's discrete latents with straight-through gradients. "gaussian":
    Dreamer v1's diagonal Gaussian."""
    deter: int = 128
    """Units of the GRU's deterministic state h. V3 (size S, 12M): 512; v1: 200.
    DEVIATION: 128."""
    stoch: int = 8
    """Categorical latent variables (or Gaussian dimensions). V3: 32. DEVIATION: 8."""
    classes: int = 8
    """Classes per categorical latent. V3: 32 (v1: none). DEVIATION: 8."""
    unimix: float = 0.01
    """Uniform mix of the categorical probabilities. V3: 1 %."""
    hidden: int = 128
    """Units of the MLPs (heads, state encoder/decoder, actor, critic). V3 (size S): 512.
    DEVIATION: 128."""
    layers: int = 2
    """Hidden layers of those MLPs. V3 (size S): 2 (encoder/decoder 3). v1: 3 (heads)."""
    cnn_depth: int = 16
    """Channels of the first convolution, doubling per stride-2 stage. V3 (size S): 32.
    DEVIATION: 16."""
    model_lr: float = 3e-4
    """Adam step size of the world model. V3: 1e-4 (LaProp, eps 1e-20); v1: 6e-4.
    DEVIATION: 3e-4 with plain Adam: our update budget is a tenth of the papers'."""
    batch_size: int = 16
    """Replayed sequences per update. V3: 16."""
    seq_len: int = 32
    """Steps per replayed sequence. V3: 64. DEVIATION: 32 (the CPU configuration)."""
    kl_free: float = 1.0
    """Free nats of each KL term. V3: 1."""
    kl_dyn: float = 0.5
    """Scale of the dynamics KL (trains the prior). V3: 0.5."""
    kl_rep: float = 0.1
    """Scale of the representation KL (trains the posterior). V3: 0.1."""
    reward_bins: int = 255
    """Two-hot bins of the reward and critic heads in symlog space, [-20, 20]. V3: 255."""
    model_grad_clip: float = 1000.0
    """Gradient norm clip of the world model. V3: 1000."""
    replay_size: int = 1_000_000
    """Steps the replay holds. V3: 1e6 (all of our run)."""

    # -- behaviour (actor and critic in imagination) ----------------------------------------
    horizon: int = 15
    """Imagination horizon H. V3 and v1: 15."""
    lam: float = 0.95
    """lambda of the lambda-returns. V3 and v1: 0.95."""
    imagine_starts: int = 256
    """Posterior states of the replayed batch that start imagined trajectories. V3: all
    16 x 64 = 1024. DEVIATION: 256 of the 512 ("a subset of the replayed states")."""
    actor_gradient: str = "dynamics"
    """How the actor learns. "dynamics": backpropagate the lambda-returns through the
    learned dynamics (v1; V3 uses it too for continuous control in its ablations).
    "reinforce": the score-function estimator with the critic as baseline (V3's default)."""
    entropy: float = 3e-4
    """Entropy bonus eta of the actor. V3: 3e-4."""
    actor_lr: float = 1e-4
    """Adam step size of the actor. V3: 3e-5. DEVIATION: 1e-4 (fewer updates here)."""
    critic_lr: float = 1e-4
    """Adam step size of the critic. V3: 3e-5. DEVIATION: 1e-4 (fewer updates here)."""
    slow_critic_mix: float = 0.02
    """The slow critic moves this share towards the critic every update. V3: 0.02."""
    critic_target: str = "slow"
    """Where the lambda-returns' bootstrap values come from. "slow": the slow critic (v2's
    target network). "v3": the critic itself, and the slow critic only regularises it
    (V3: the critic also learns the slow critic's value, with weight ``slow_critic_reg``).
    OUR CHOICE ("slow", the default, kept so that the first Dreamer settings' runs can be
    rerun; ``V3_BEHAVIOUR`` sets "v3"): a target network."""
    slow_critic_reg: float = 1.0
    """Weight of the critic's regulariser towards the slow critic with
    ``critic_target="v3"``. V3: 1."""
    return_decay: float = 0.99
    """Decay of the moving 5th-95th percentile range S of the returns; the actor's
    objective is divided by max(1, S). V3: 0.99 (percentiles 5 and 95)."""
    actor_grad_clip: float = 100.0
    """Gradient norm clip of actor and critic. V3: 100."""
    min_std: float = 0.1
    """Smallest standard deviation of the actor's Gaussian (before tanh). V3: 0.1."""
    max_std: float = 1.0
    """Largest standard deviation of the actor's Gaussian. V3: 1."""

    RULES: ClassVar[dict] = {
        **RobotRunConfig.RULES, "observation": one_of(OBSERVATIONS), "train_every": count(1),
        "image_size": count(8), "frame": one_of(FRAMES), "robot_min_pixels": real(low=0.0),
        "robot_colour": one_of(tuple(ROBOT_COLOURS)),
        "latent": one_of(LATENTS), "deter": count(1), "stoch": count(1), "classes": count(1),
        "unimix": fraction, "hidden": count(1), "layers": count(1), "cnn_depth": count(1),
        "model_lr": learning_rate, "batch_size": count(1), "seq_len": count(2),
        "kl_free": real(low=0.0), "kl_dyn": real(low=0.0), "kl_rep": real(low=0.0),
        "reward_bins": count(2), "model_grad_clip": real(low=0.0, low_open=True),
        "replay_size": count(2), "horizon": count(1), "lam": fraction,
        "imagine_starts": count(1), "actor_gradient": one_of(ACTOR_GRADIENTS),
        "entropy": real(low=0.0), "actor_lr": learning_rate, "critic_lr": learning_rate,
        "slow_critic_mix": fraction, "critic_target": one_of(CRITIC_TARGETS),
        "slow_critic_reg": real(low=0.0), "return_decay": fraction,
        "actor_grad_clip": real(low=0.0, low_open=True),
        "min_std": real(low=0.0, low_open=True), "max_std": real(low=0.0, low_open=True)}

    def __post_init__(self):
        super().__post_init__()
        size = self.image_size
        if self.observation == "pixels" and (size < 16 or size & (size - 1)):
            raise ValueError(f"image_size must be a power of 2, at least 16, got {size}")
        if self.observation == "pixels" and self.frame == "fit" and self.env_id is None:
            n_rows, n_cols = self._maze_shape()
            width, halvings = size * n_cols / n_rows, size // 4  # the CNN halves to 4 high
            if width != int(width) or int(width) % halvings:
                raise ValueError(f"frame='fit' makes the frame image_size * n_cols / n_rows = "
                                 f"{size} * {n_cols} / {n_rows} pixels wide, which must be a "
                                 f"whole multiple of {halvings} (the CNN halves it as often as "
                                 "the height); use frame='square' or another image_size")
        if self.min_std > self.max_std:
            raise ValueError(f"min_std ({self.min_std}) cannot exceed max_std ({self.max_std})")
        if self.env_id is not None and self.observation == "pixels":
            raise ValueError(f"observation='pixels' draws the robot maze; {self.env_id} is "
                             "learned from its state (observation='state')")

    @classmethod
    def paper_like(cls, **overrides) -> "DreamerConfig":
        """Closer to DreamerV3 (size S), for a GPU: 64 x 64 images, 512-unit GRU and MLPs,
        32 x 32 latents, sequences of 64, all replayed states start imaginations."""
        values = dict(image_size=64, deter=512, stoch=32, classes=32, hidden=512, cnn_depth=32,
                      seq_len=64, imagine_starts=1024, model_lr=1e-4, actor_lr=3e-5,
                      critic_lr=3e-5, train_every=2, robot_min_pixels=0.0)
        values.update(overrides)
        return cls(**values)

    def _maze_shape(self) -> tuple[int, int]:
        maze = parse_maze(self.maze_map) if self.maze_map is not None else dyna_maze()
        return maze.shape

    @property
    def image_shape(self) -> tuple[int, int]:
        """(height, width) of the pixel observation (see ``frame``)."""
        if self.frame == "square":
            return (self.image_size, self.image_size)
        n_rows, n_cols = self._maze_shape()
        return (self.image_size, self.image_size * n_cols // n_rows)

    @property
    def obs_shape(self) -> tuple:
        """The stored observation: the image, or the state vector of the task (the maze's
        4 numbers, or ``env_id``'s, read from its observation space)."""
        if self.observation == "pixels":
            return self.image_shape + (3,)
        return (4,) if self.env_id is None else (self.dimensions()[0],)

    @property
    def obs_dtype(self):
        """How observations are stored: images as uint8 (a quarter of float32's memory),
        states as float32."""
        return np.uint8 if self.observation == "pixels" else np.float32

    def env_settings(self) -> dict:
        """The robot world of these settings, with this run's observation."""
        return {**super().env_settings(), "observation": self.observation,
                "size": self.image_size, "width": self.image_shape[1],
                "min_robot_pixels": self.robot_min_pixels, "robot_colour": self.robot_colour}
