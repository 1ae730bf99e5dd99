"""Model-predictive control as the learner of the report's Dyna loop.

Dyna plans by replaying hypothetical experience into a value function; MPC plans at the
moment of acting instead: decision-time planning. In ``dyna.run_dyna`` this is the same
loop with N = 0 hypothetical experiences and a learner whose ``act`` is a search: from the current state,
candidate action sequences are rolled through the learned ensemble (each candidate
through one randomly chosen elite, its mean prediction -- trajectory sampling), their
predicted rewards summed (and, optionally, ``gamma^k V(s_k)`` added from a learned value
function), the best first action executed, and the search repeated at the next step.
The world model is the ensemble MBPO uses too, learned from real steps as in MBPO
(``robot.world_models.EnsembleModel``).
"""

from __future__ import annotations

import copy

import numpy as np
import torch

from ..errors import NonFiniteError
from ..robot.parts import RobotLearner
from ..robot.batched import BatchedMLP
from ..robot.replay import ReplayBuffer
from ..robot.world_models import EnsembleModel
from ..seeding import numpy_generator, torch_generator
from .planners import CEM, RandomShooting


class ValueFunction(torch.nn.Module):
    """V(s) learned by TD(0) from real transitions, with a slow target copy."""

    def __init__(self, obs_dim: int, hidden: int, layers: int, lr: float, gamma: float, tau: float,
                 generator: torch.Generator | None = None):
        super().__init__()
        self.net = BatchedMLP(1, obs_dim, 1, hidden, layers, generator=generator)
        self.target = copy.deepcopy(self.net).requires_grad_(False)
        self.gamma, self.tau = gamma, tau
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=lr)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs.reshape(1, -1, obs.shape[-1]))[0, :, 0].reshape(obs.shape[:-1])

    def update(self, batch: dict) -> float:
        with torch.no_grad():
            future = self.target(batch["next_obs"].reshape(1, -1, batch["next_obs"].shape[-1]))[0, :, 0]
            target = batch["reward"] + self.gamma * (1 - batch["terminal"]) * future
        loss = ((self(batch["obs"]) - target) ** 2).mean()
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        with torch.no_grad():
            for p, p_target in zip(self.net.parameters(), self.target.parameters()):
                p_target.lerp_(p, self.tau)
        value = loss.item()
        if not np.isfinite(value):
            raise NonFiniteError(f"the value function's loss became {value}")
        return value


class MPCLearner(RobotLearner):
    """The loop's learner for MPC: ``act`` plans with the world model; ``update`` stores
    the real transition (the model part refits on it) and trains the value function."""

    n_lanes = 1
    side_by_side = True  # every action is a search: an evaluation's trials search at once

    def __init__(self, config, obs_dim: int, act_dim: int, streams: dict, real: ReplayBuffer,
                 model: EnsembleModel, is_terminal):
        self.config, self.is_terminal, self.act_dim = config, is_terminal, act_dim
        self.device = torch.device(config.device)
        self.generator = torch_generator(streams["learner_act"], self.device)
        self.rng = numpy_generator(streams["learner_batches"])
        self.real = real  # the real buffer, which the world model fits
        self.model = model  # the world model the planner searches
        kind = {"cem": CEM, "random": RandomShooting}[config.planner]
        extra = ({"iterations": config.cem_iterations, "elite_fraction": config.cem_elite_fraction}
                 if config.planner == "cem" else {})
        self.planner = kind(config.horizon, act_dim, candidates=config.candidates,
                            generator=self.generator, device=self.device, **extra)
        self.value = (ValueFunction(obs_dim, config.value_hidden, config.value_layers, config.value_lr,
                                    config.gamma, config.value_tau,
                                    generator=torch_generator(streams["learner_init"])).to(self.device)
                      if config.value_bootstrap else None)
        self.real_steps, self.updates, self.plans = 0, 0, 0
        self.last_losses: dict = {}

    def new_trial(self) -> None:
        """A new trial: the warm-started plan of the last one is dropped."""
        self.planner.reset()

    # -- planning --------------------------------------------------------------------------
    def predicted_returns(self, obs: np.ndarray, actions: torch.Tensor,
                          members: torch.Tensor | None = None) -> torch.Tensor:
        """Sum of predicted rewards (discounted by gamma) of each candidate, plus
        gamma^k V(s_k) where a value function is used; a candidate that reaches G stops
        earning there. ``obs``: (lanes, obs_dim), each lane's state; ``actions``: (lanes, n,
        k, act_dim), each lane's candidates; returns (lanes, n).

        Each candidate is followed through one elite (``members``, (lanes, n): its elite's
        position, drawn at random if not given -- trajectory sampling), all candidates of
        all lanes and elites in one batched pass per step: candidates are sorted by elite
        into an (elites, per elite) block, padded where the elites' shares differ."""
        ens = self.model.ensemble
        lanes, n, horizon, _ = actions.shape
        e = ens.n_elites
        if members is None:
            members = torch.randint(0, e, (lanes, n), generator=self.generator, device=self.device)
        members, actions = members.reshape(-1), actions.reshape(lanes * n, horizon, self.act_dim)
        start = torch.as_tensor(np.asarray(obs), dtype=torch.float32, device=self.device)
        start = start.reshape(lanes, -1).repeat_interleave(n, dim=0)  # each candidate's lane's state
        counts = torch.bincount(members, minlength=e)
        per = int(counts.max())
        slot = torch.zeros(lanes * n, dtype=torch.long, device=self.device)  # place within its elite's row
        order = torch.argsort(members, stable=True)
        starts = torch.cumsum(counts, 0) - counts
        slot[order] = torch.arange(lanes * n, device=self.device) - starts[members[order]]
        grouped = torch.zeros((e, per, horizon, self.act_dim), device=self.device)
        grouped[members, slot] = actions
        state = torch.zeros((e, per, start.shape[-1]), device=self.device)  # padding rows stay at 0
        state[members, slot] = start
        total = torch.zeros((e, per), device=self.device)
        alive = torch.ones((e, per), device=self.device)
        discount = 1.0
        for t in range(horizon):
            state, reward = ens.mean_step(state, grouped[:, :, t])
            total = total + discount * alive * reward
            alive = alive * (~self.is_terminal(state)).float()
            discount *= self.config.gamma
        if self.value is not None:
            total = total + discount * alive * self.value(state)
        return total[members, slot].reshape(lanes, n)

    def new_trials(self, lanes: int) -> None:
        """``lanes`` trials start side by side (the evaluation's): one search each."""
        self.planner.reset(lanes)

    @torch.no_grad()
    def act(self, lanes, x, hypothetical: bool = False) -> np.ndarray:
        """Step 3 as a search: plan from ``x`` with the world model, do the first action
        (uniformly random before ``init_steps`` and before the first fit)."""
        if hypothetical:
            raise RuntimeError("MPC makes no hypothetical experience: run it with N = 0")
        return self._plan(np.asarray(x), None)

    def _plan(self, x: np.ndarray, trials) -> np.ndarray:
        """Each row of ``x`` planned in its own search (``trials``: which of the searches
        of ``new_trials``; the one search of a training trial when None)."""
        if self.real_steps < self.config.init_steps or not self.model.ensemble.trained:
            a = torch.rand((len(x), self.act_dim), generator=self.generator, device=self.device) * 2 - 1
            return a.cpu().numpy().astype(np.float64)
        plan = self.planner.plan(lambda actions: self.predicted_returns(x, actions), lanes=trials)
        self.plans += len(x)
        return plan[:, 0].cpu().numpy().astype(np.float64)

    @torch.no_grad()
    def mean_action(self, obs, trials=None) -> np.ndarray:
        """Evaluation acts as training does: by planning (MPC has no separate policy);
        ``trials``: which of the side-by-side trials of ``new_trials`` these rows are."""
        return self._plan(np.asarray(obs), trials)

    # -- learning --------------------------------------------------------------------------
    def update(self, lanes, x, a, r, x_next, mask=None, hypothetical: bool = False):
        """Step 5: store the real transition (the world model refits on the buffer) and,
        with a value bootstrap, V LEARNS by TD(0)."""
        if hypothetical:
            raise RuntimeError("MPC makes no hypothetical experience to learn from: run it with N = 0")
        x, a = np.asarray(x).reshape(-1, x.shape[-1]), np.asarray(a).reshape(-1, self.act_dim)
        r, x_next = np.asarray(r).reshape(-1), np.asarray(x_next).reshape(-1, x.shape[-1])
        self.real.add(x, a, r, x_next, self.is_terminal(x_next))
        self.real_steps += 1
        if self.value is None or self.real_steps < self.config.init_steps:
            return
        for _ in range(self.config.value_updates_per_step):
            batch = self.real.sample(self.config.value_batch_size, self.rng)
            batch = {k: torch.as_tensor(v.astype(np.float32), device=self.device) for k, v in batch.items()}
            self.last_losses = {"critic_loss": self.value.update(batch)}
            self.updates += 1

    def state_dict(self) -> dict:
        state = {"generator": self.generator.get_state(), "rng": self.rng.bit_generator.state,
                 "real": self.real.state_dict(), "real_steps": self.real_steps,
                 "updates": self.updates, "plans": self.plans}
        if self.value is not None:
            state["value"] = self.value.state_dict()
            state["value_optimizer"] = self.value.optimizer.state_dict()
        if isinstance(self.planner, CEM):
            state["cem"] = {"mean": self.planner.mean, "std": self.planner.std}
        return state

    def load_state_dict(self, state: dict) -> None:
        self.generator.set_state(state["generator"])
        self.rng.bit_generator.state = state["rng"]
        self.real.load_state_dict(state["real"])
        self.real_steps, self.updates, self.plans = (int(state["real_steps"]), int(state["updates"]),
                                                      int(state["plans"]))
        if self.value is not None:
            self.value.load_state_dict(state["value"])
            self.value.optimizer.load_state_dict(state["value_optimizer"])
        if "cem" in state:  # (a checkpoint from before lanes keeps one search unbatched)
            mean, std = state["cem"]["mean"], state["cem"]["std"]
            self.planner.mean, self.planner.std = (mean[None], std[None]) if mean.dim() == 2 else (mean, std)
