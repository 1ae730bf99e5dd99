"""Every setting of a Dreamer run, in one place.

Each field names the paper's value -- DreamerV3 (Hafner et al. 2023, appendix, table of
hyperparameters) unless said otherwise, Dreamer v1 (Hafner et al. 2020) where V3 has no
counterpart -- and ours where the CPU budget of this package (2 cores, no GPU; a run must
fit in about an hour) forces a smaller one. Each difference is marked ``DEVIATION:`` and
listed in the README's deviations table. ``DreamerConfig.paper_like()`` gives the larger
configuration meant for ``--device cuda``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from ..worlds.robot_env import RobotMazeEnv

OBSERVATIONS = ("state", "pixels")
LATENTS = ("categorical", "gaussian")
ACTOR_GRADIENTS = ("dynamics", "reinforce")


@dataclass
class DreamerConfig:
    # -- the run ------------------------------------------------------------------------
    observation: str = "state"
    """"pixels": the robot's top-down image (CNN encoder and decoder). "state": position
    and velocity (MLP encoder and decoder), far cheaper, and it tells "is the latent model
    right" apart from "is the image pipeline right" (issue 9)."""
    total_steps: int = 6000
    """Real environment steps. V3: 1e5-1e6 (DMC). DEVIATION: 6000, as MBPO here (the same
    world and budget), so the agents can be compared step for step."""
    init_steps: int = 500
    """Real steps with uniformly random actions before learning starts (the replay's
    prefill). V3 prefills 1e4 DMC steps (v1: 5 episodes). DEVIATION: 500, as MBPO here."""
    max_episode_steps: int = 200
    """A trial is cut (truncated, not terminal) after this many steps."""
    train_every: int = 1
    """Real steps per training update (world model, then behaviour). V3's replay ratio 512
    replayed steps per env step = one update of 16 x 64 per 2 env steps. DEVIATION: one
    update of 16 x 32 per real step (ratio 512), the issue's "about one update per env step"."""

    # -- the world (as MBPO's) -------------------------------------------------------------
    maze_map: str | None = None
    """A text map of the maze; None: the report's Fig. 2 maze."""
    shaping: bool | str = "smooth"
    """Shaping as in MBPO (``mbpo.config``): minus the maze distance from the exact position."""
    shaping_gamma: float = 1.0
    """The discount inside the shaping term, as in MBPO (undiscounted; see ``mbpo.config``)."""
    action_noise: float = 0.1
    """Gaussian noise on the command, as in MBPO (so a success *rate* exists)."""
    p: float = 1.0
    """Probability that the command is applied as given (the report's P)."""
    image_size: int = 32
    """Side of the pixel observation. V3: 64. DEVIATION: 32 on the CPU (an update costs
    about a quarter); ``paper_like`` uses 64."""
    robot_min_pixels: float = 3.0
    """The robot is drawn at least this many pixels across (issue 9). At 32 px the maze's
    cells are 3.6 px and the robot's true 0.6-cell disc would be 2.1 px. DEVIATION: drawn
    larger than it is physically; collisions use the physical size."""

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
    """Steps per replayed sequence. V3: 64. DEVIATION: 32 (the issue's CPU configuration)."""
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
    gamma: float = 0.99
    """Discount. V3: 0.997 (horizon 333). DEVIATION: 0.99, as SAC and MBPO here, so the
    agents value the same trade-off between time and reward."""
    lam: float = 0.95
    """lambda of the lambda-returns. V3 and v1: 0.95."""
    imagine_starts: int = 256
    """Posterior states of the replayed batch that start imagined trajectories. V3: all
    16 x 64 = 1024. DEVIATION: 256 of the 512 (the issue: "a subset of the replayed states")."""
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
    """The slow critic moves this share towards the critic every update. V3: 0.02.
    OUR CHOICE: the slow critic gives the bootstrap values of the lambda-returns (v2's
    target network); V3 uses it only as a regulariser of the critic."""
    return_decay: float = 0.99
    """Decay of the moving 5th-95th percentile range S of the returns; the actor's
    objective is divided by max(1, S). V3: 0.99 (percentiles 5 and 95)."""
    actor_grad_clip: float = 100.0
    """Gradient norm clip of actor and critic. V3: 100."""
    min_std: float = 0.1
    """Smallest standard deviation of the actor's Gaussian (before tanh). V3: 0.1."""
    max_std: float = 1.0
    """Largest standard deviation of the actor's Gaussian. V3: 1."""

    # -- evaluation and bookkeeping ---------------------------------------------------------
    eval_every: int = 500
    """Real steps between evaluations (mean action, ``eval_episodes`` fixed-seed trials)."""
    eval_episodes: int = 10
    """Trials per evaluation."""
    checkpoint_every: int = 1000
    """Real steps between checkpoints (taken at the next trial boundary)."""
    device: str = "cpu"
    """torch device: "cpu" or "cuda"."""
    threads: int | None = 1
    """torch threads (None: torch's default). One per run: two runs share the 2 cores."""

    def __post_init__(self):
        checks = {"observation": (self.observation, OBSERVATIONS), "latent": (self.latent, LATENTS),
                  "actor_gradient": (self.actor_gradient, ACTOR_GRADIENTS)}
        for name, (value, allowed) in checks.items():
            if value not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
        positive = ("total_steps", "max_episode_steps", "train_every", "deter", "stoch", "classes",
                    "hidden", "layers", "cnn_depth", "batch_size", "seq_len", "horizon",
                    "imagine_starts", "eval_every", "eval_episodes", "reward_bins")
        for name in positive:
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")
        if self.seq_len < 2:
            raise ValueError(f"seq_len must be at least 2, got {self.seq_len}")
        if self.init_steps < 0:
            raise ValueError(f"init_steps must be >= 0, got {self.init_steps}")
        size = self.image_size
        if self.observation == "pixels" and (size < 16 or size & (size - 1)):
            raise ValueError(f"image_size must be a power of 2, at least 16, got {size}")
        for name in ("gamma", "lam", "unimix", "slow_critic_mix", "return_decay"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if not 0 < self.min_std <= self.max_std:
            raise ValueError("need 0 < min_std <= max_std")

    @classmethod
    def paper_like(cls, **overrides) -> "DreamerConfig":
        """Closer to DreamerV3 (size S), for a GPU: 64 x 64 images, 512-unit GRU and MLPs,
        32 x 32 latents, sequences of 64, all replayed states start imaginations."""
        values = dict(image_size=64, deter=512, stoch=32, classes=32, hidden=512, cnn_depth=32,
                      seq_len=64, imagine_starts=1024, model_lr=1e-4, actor_lr=3e-5,
                      critic_lr=3e-5, train_every=2, robot_min_pixels=0.0)
        values.update(overrides)
        return cls(**values)

    @property
    def obs_shape(self) -> tuple:
        return (self.image_size, self.image_size, 3) if self.observation == "pixels" else (4,)

    @property
    def obs_dtype(self):
        """How observations are stored: images as uint8 (a quarter of float32's memory),
        states as float32."""
        return np.uint8 if self.observation == "pixels" else np.float32

    def make_env(self):
        """The robot world of these settings, with this run's observation."""
        return RobotMazeEnv(observation=self.observation, size=self.image_size,
                            min_robot_pixels=self.robot_min_pixels, maze_map=self.maze_map,
                            shaping=self.shaping, gamma=self.shaping_gamma,
                            action_noise=self.action_noise, p=self.p)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> "DreamerConfig":
        known = {f.name for f in fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise ValueError(f"unknown Dreamer settings: {sorted(unknown)}")
        return cls(**values)
