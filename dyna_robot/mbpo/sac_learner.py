"""MBPO's learner as the Dyna loop's ``Learner``: soft actor-critic fed real and
hypothetical experience.

=================  ==========================  =======================================
part               report §1 (lookup table)    MBPO
=================  ==========================  =======================================
world              the grid maze               ``robot.world.RobotWorld``: the pymunk robot
world model        table of (x, a) -> (r, x')  ``robot.world_models.EnsembleModel``
step 2 (starts)    a random visited state      ``rollout_batch`` states of the real buffer
step 4 (answer)    the table's entry           a sample of a random elite; k steps long
learner, step 5    eq. (1) on Q-hat            ``SACLearner``: store, then G SAC updates
=================  ==========================  =======================================

One lane (one run) per process: seeds run side by side as processes (``infra.sweep``),
not as lanes, because a run is a few networks and a lane axis over them would buy nothing.
"""

from __future__ import annotations

import numpy as np
import torch

from ..robot.parts import RobotLearner
from ..robot.replay import ReplayBuffer
from ..seeding import numpy_generator, torch_generator
from .sac import SAC


class SACLearner(RobotLearner):
    """The loop's learner: real and hypothetical experience go to separate buffers, and
    every real step is followed by G SAC updates on batches that mix them (``real_ratio``).

    Before ``init_steps`` real steps it acts uniformly at random and does not learn.
    """

    n_lanes = 1

    def __init__(self, config, obs_dim: int, act_dim: int, streams: dict, real: ReplayBuffer,
                 is_terminal):
        self.config, self.is_terminal = config, is_terminal
        self.device = torch.device(config.device)
        self.generator = torch_generator(streams["learner_act"], self.device)
        init = torch_generator(streams["learner_init"])
        self.sac = SAC(obs_dim, act_dim, hidden=config.sac_hidden, layers=config.sac_layers,
                       lr=config.sac_lr, gamma=config.gamma, tau=config.tau,
                       target_entropy=config.target_entropy, init_alpha=config.init_alpha,
                       generator=init).to(self.device)
        self.rng = numpy_generator(streams["learner_batches"])  # minibatch draws
        self.real = real  # the real buffer, which the world model reads too
        k_max = config.rollout_max_length
        capacity = config.rollout_batch * k_max * config.epoch_length * config.model_retain_epochs
        # the hypothetical experience, for MBPO; model-free SAC has none to keep
        self.model_buffer = ReplayBuffer(capacity, obs_dim, act_dim) if config.use_model else None
        self.act_dim = act_dim
        self.real_steps, self.updates = 0, 0
        self.last_losses: dict = {}

    def _tensor(self, a) -> torch.Tensor:
        return torch.as_tensor(np.asarray(a), dtype=torch.float32, device=self.device)

    @torch.no_grad()
    def act(self, lanes, x, hypothetical: bool = False) -> np.ndarray:
        """Step 3: an action sampled from the policy (uniform while exploring), for real
        and hypothetical states alike."""
        x = np.asarray(x)
        flat = x.reshape(-1, x.shape[-1])
        if self.real_steps < self.config.init_steps:
            a = torch.rand((len(flat), self.act_dim), generator=self.generator, device=self.device) * 2 - 1
        else:
            a, _ = self.sac.actor.sample(self._tensor(flat), self.generator)
        return a.cpu().numpy().astype(np.float64).reshape(x.shape[:-1] + (self.act_dim,))

    @torch.no_grad()
    def mean_action(self, obs) -> np.ndarray:
        return self.sac.actor.mean_action(self._tensor(obs)).cpu().numpy().astype(np.float64)

    def update(self, lanes, x, a, r, x_next, mask=None, hypothetical: bool = False):
        """Step 5. Hypothetical experience is stored for later batches; a real one is stored
        and then the policy LEARNS (G SAC updates) -- the continuous counterpart of eq. (1)."""
        x, a, r, x_next = (np.asarray(v) for v in (x, a, r, x_next))
        obs_dim = x.shape[-1]
        x, a = x.reshape(-1, obs_dim), a.reshape(-1, self.act_dim)
        r, x_next = r.reshape(-1), x_next.reshape(-1, obs_dim)
        if mask is not None:
            keep = np.asarray(mask).reshape(-1)
            x, a, r, x_next = x[keep], a[keep], r[keep], x_next[keep]
        terminal = self.is_terminal(x_next)
        if hypothetical:  # (only MBPO, whose model_buffer exists, makes any)
            self.model_buffer.add(x, a, r, x_next, terminal)
            return
        self.real.add(x, a, r, x_next, terminal)
        self.real_steps += 1
        if self.real_steps < self.config.init_steps:
            return
        for _ in range(self.config.updates_per_step):
            self.last_losses = self.sac.update(self._batch(), self.generator)
            self.updates += 1

    def _batch(self) -> dict[str, torch.Tensor]:
        """``real_ratio`` of the batch from real experience, the rest hypothetical (all
        real while the model buffer is empty, and always for model-free SAC)."""
        n = self.config.sac_batch_size
        imagined = 0 if self.model_buffer is None else len(self.model_buffer)
        n_real = n if imagined == 0 else int(round(n * self.config.real_ratio))
        parts = [self.real.sample(n_real, self.rng)]
        if n_real < n:
            parts.append(self.model_buffer.sample(n - n_real, self.rng))
        batch = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
        return {k: self._tensor(v.astype(np.float32)) for k, v in batch.items()}

    def new_trial(self) -> None:
        """Nothing is carried within a trial."""

    @torch.no_grad()
    def action_value(self, obs, action=None) -> float:
        """The critic's own estimate Q(s, a), the smaller of SAC's twin critics (``action``
        None: the mean action at ``obs``); ``robot.trial_record`` keeps it at a trial's start
        and end."""
        if action is None:
            action = self.mean_action(np.asarray(obs)[None])[0]
        as_tensor = lambda v: torch.as_tensor(np.asarray(v)[None], dtype=torch.float32)  # noqa: E731
        return float(self.sac.q_values(self.sac.critic, as_tensor(obs), as_tensor(action)).min(dim=0).values)

    def state_dict(self) -> dict:
        return {"sac": self.sac.state_dict(), "optimizers": self.sac.optimizer_state_dict(),
                "generator": self.generator.get_state(), "rng": self.rng.bit_generator.state,
                "real": self.real.state_dict(),
                "model_buffer": None if self.model_buffer is None else self.model_buffer.state_dict(),
                "real_steps": self.real_steps, "updates": self.updates}

    def load_state_dict(self, state: dict) -> None:
        self.sac.load_state_dict(state["sac"])
        self.sac.load_optimizer_state_dict(state["optimizers"])
        self.generator.set_state(state["generator"])
        self.rng.bit_generator.state = state["rng"]
        self.real.load_state_dict(state["real"])
        if self.model_buffer is not None:  # (model-free SAC's older checkpoints kept an empty one)
            self.model_buffer.load_state_dict(state["model_buffer"])
        self.real_steps, self.updates = int(state["real_steps"]), int(state["updates"])
