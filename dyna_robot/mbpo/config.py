"""Every setting of an MBPO (or model-free SAC) run, in one place.

Each field names the MBPO paper's value (Janner et al. 2019, appendix C, and the reference
code's defaults) and ours where they differ. Differences are forced by the CPU budget of
this package (a run must fit in minutes on 2 cores, the reference costs about 0.5 s per
real step) or by the task (a small 2-D maze, not a MuJoCo body); each is marked
``DEVIATION:`` and listed in the README's deviations table.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields

from ..worlds.robot_env import RobotMazeEnv


@dataclass
class MBPOConfig:
    # -- the run ------------------------------------------------------------------------
    total_steps: int = 6000
    """Real environment steps. Paper: 100k-300k (MuJoCo). DEVIATION: 6000, the robot maze
    is solved in thousands of steps, and a run must fit the CPU budget."""
    use_model: bool = True
    """False: the world model is switched off, leaving model-free SAC (the baseline)."""
    world_model: str = "ensemble"
    """"ensemble": MBPO's learned model. "simulator": the pymunk simulator itself answers
    the hypothetical steps -- a perfect model (the report's comparisons with a perfect
    model, §3), to tell "is the loop right" apart from "is the learned model right"."""
    init_steps: int = 500
    """Real steps with uniformly random actions before learning starts. Paper: 5000.
    DEVIATION: 500, a tenth, in proportion to the shorter run."""
    epoch_length: int = 1000
    """Real steps per epoch (the unit of the rollout-length schedule). Paper: 1000."""
    max_episode_steps: int = 200
    """A trial is cut (truncated, not terminal) after this many steps: the robot's
    Gymnasium ``TimeLimit``."""

    # -- the world ------------------------------------------------------------------------
    maze_map: str | None = None
    """A text map of the maze (``worlds.maze``); None: the report's Fig. 2 maze."""
    shaping: bool | str = "smooth"
    """Potential-based shaping with the maze distance to G (issue 7: "on the robot with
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
    """Discount of SAC. Paper: 0.99."""

    # -- the world model --------------------------------------------------------------------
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

    # -- hypothetical experience -------------------------------------------------------------
    rollout_batch: int = 400
    """Branches started per real step (their starts are states of the real buffer). Paper:
    100 000 every 250 steps, i.e. 400 per step; we start them every step."""
    rollout_min_length: int = 1
    """k at the start of the schedule. Paper (Hopper): 1."""
    rollout_max_length: int = 5
    """k at its end. Paper: 15 (Hopper), 1 (HalfCheetah), 25 (Ant). DEVIATION: 5, the
    notes' "k about 5" for a world with contacts."""
    rollout_min_epoch: int = 1
    """Epoch where k starts to grow. Paper (Hopper): 20 of 125. DEVIATION: 1 of 6."""
    rollout_max_epoch: int = 4
    """Epoch where k reaches its maximum. Paper (Hopper): 100. DEVIATION: 4."""
    model_retain_epochs: int = 1
    """Epochs of hypothetical experience kept in the model buffer (its capacity is
    rollout_batch x k_max x epoch_length x this, as MBPO's). Paper: 1."""
    max_disagreement: float | None = None
    """Stop a branch where the elites' disagreement (std of their next-state means) exceeds
    this; None: never (as the paper)."""

    # -- the learner (SAC) -------------------------------------------------------------------
    updates_per_step: int = 10
    """G, SAC gradient steps per real step. Paper: 20 (Hopper, Walker), 40 (others).
    DEVIATION: 10, the CPU budget (each update is a few milliseconds here)."""
    real_ratio: float = 0.05
    """Share of each SAC batch drawn from real experience (the rest hypothetical). Paper: 0.05."""
    sac_batch_size: int = 256
    """SAC batch. Paper: 256."""
    sac_hidden: int = 128
    """Units per hidden layer of actor and critics. Paper: 256. DEVIATION: 128, half the
    cost per update on this CPU; the task's state has 4 numbers, not 11-111."""
    sac_layers: int = 2
    """Hidden layers. Paper: 2."""
    sac_lr: float = 3e-4
    """Adam step size of actor, critics and temperature. Paper: 3e-4."""
    tau: float = 0.005
    """Polyak rate of the target critics. Paper: 0.005."""
    init_alpha: float = 0.1
    """The entropy temperature's starting value (it is learned from there). Reference
    code: 1.0. DEVIATION: 0.1, the maze's rewards are about 0.1-1 per step, not the
    1-10 of MuJoCo; at 1.0 the entropy bonus outweighs them for thousands of updates."""
    target_entropy: float | None = None
    """Entropy target of the temperature; None: -action_dim (paper)."""
    replay_size: int = 1_000_000
    """Capacity of the real buffer (never full here). Paper: 1e6."""

    # -- planning at every step instead (MPC, issue 8; ``learner="mpc"``) --------------------------
    learner: str = "sac"
    """"sac": MBPO's learner (Dyna: plan by replaying hypothetical experience). "mpc": plan
    at every step with the model (``mpc.agent.MPCLearner``); no hypothetical experience."""
    planner: str = "cem"
    """MPC's optimiser: "cem" (cross-entropy method) or "random" (random shooting)."""
    horizon: int = 10
    """MPC: steps of each candidate action sequence (PETS: 15-30)."""
    candidates: int = 500
    """MPC: candidate sequences per optimiser iteration (PETS: 400-500)."""
    cem_iterations: int = 5
    """CEM iterations per real step (PETS: 5)."""
    cem_elite_fraction: float = 0.1
    """Share of candidates CEM refits to (PETS: 40 of 400)."""
    value_bootstrap: bool = False
    """MPC: add gamma^k V(s_k), a value function learned by TD(0) from real transitions."""
    value_updates_per_step: int = 5
    """MPC: TD(0) updates of V per real step (batch ``sac_batch_size``)."""

    # -- measuring and saving ------------------------------------------------------------------
    eval_every: int = 500
    """Real steps between evaluations (at the next trial boundary)."""
    eval_episodes: int = 10
    """Evaluation trials, with the policy's mean action, in a separate seeded copy of the
    world."""
    checkpoint_every: int = 1000
    """Real steps between checkpoints (at the next trial boundary); 0: none."""
    device: str = "cpu"
    """Torch device ("cpu" or "cuda")."""
    threads: int | None = 1
    """Torch threads (None: torch's default). One per run, so runs in parallel do not
    oversubscribe the cores."""

    extra: dict = field(default_factory=dict)
    """Free-form notes saved with the configuration (for example the experiment's name)."""

    def __post_init__(self):
        positive = ("total_steps", "epoch_length", "max_episode_steps", "ensemble_size", "n_elites",
                    "model_hidden", "model_layers", "model_batch_size", "model_train_freq",
                    "rollout_batch", "rollout_min_length", "rollout_max_length",
                    "sac_batch_size", "sac_hidden", "sac_layers", "eval_every", "eval_episodes",
                    "model_retain_epochs", "replay_size")
        for name in positive:
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.learner not in ("sac", "mpc") or self.planner not in ("cem", "random"):
            raise ValueError(f"learner must be 'sac' or 'mpc' and planner 'cem' or 'random', "
                             f"got {self.learner!r}, {self.planner!r}")
        if self.learner == "mpc" and (not self.use_model or self.world_model != "ensemble"):
            raise ValueError("MPC plans with the learned ensemble: use_model=True, world_model='ensemble'")
        if self.horizon < 1 or self.candidates < 2 or self.cem_iterations < 1:
            raise ValueError("horizon, candidates and cem_iterations must be >= 1 (candidates >= 2)")
        if self.world_model not in ("ensemble", "simulator"):
            raise ValueError(f"world_model must be 'ensemble' or 'simulator', got {self.world_model!r}")
        if self.n_elites > self.ensemble_size:
            raise ValueError(f"n_elites ({self.n_elites}) cannot exceed ensemble_size ({self.ensemble_size})")
        if not 0.0 <= self.real_ratio <= 1.0:
            raise ValueError(f"real_ratio must lie in [0, 1], got {self.real_ratio}")
        if self.rollout_min_length > self.rollout_max_length:
            raise ValueError("rollout_min_length cannot exceed rollout_max_length")
        if self.updates_per_step < 0 or self.init_steps < 0 or self.checkpoint_every < 0:
            raise ValueError("updates_per_step, init_steps and checkpoint_every must be >= 0")

    def make_env(self):
        """The robot world of these settings (state observations), as a Gymnasium env."""
        return RobotMazeEnv(observation="state", maze_map=self.maze_map, shaping=self.shaping,
                            gamma=self.shaping_gamma, action_noise=self.action_noise, p=self.p)

    def rollout_length(self, step: int) -> int:
        """k at a real step: linear in the epoch from min to max length (MBPO's schedule)."""
        epoch = step / self.epoch_length
        span = max(self.rollout_max_epoch - self.rollout_min_epoch, 1e-9)
        share = min(max((epoch - self.rollout_min_epoch) / span, 0.0), 1.0)
        return int(round(self.rollout_min_length
                         + share * (self.rollout_max_length - self.rollout_min_length)))

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> "MBPOConfig":
        known = {f.name for f in fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise ValueError(f"unknown MBPO settings: {sorted(unknown)}")
        return cls(**values)
