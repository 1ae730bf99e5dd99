"""Two optimisers over action sequences for model-predictive control: random shooting and
the cross-entropy method (background notes, Parts 2 and 13; Chua et al. 2018, PETS).

Both maximise ``score(actions) -> (lanes, n)`` over sequences ``actions`` of shape
(lanes, n, horizon, action_dim) in [-1, 1]; the score is the model's predicted return of
each candidate (``mpc.agent``). A lane is one search: the one trial being trained on, or
each of the evaluation trials planned side by side. Every candidate of every lane of an
iteration is scored in one call, so the model sees one batch, not a Python loop.

* Random shooting: ``candidates`` sequences uniform in the action box; the best wins.
* CEM: a Gaussian per lane, time step and action coordinate; each iteration draws
  candidates from it, keeps the ``elite_fraction`` best, and moves mean and spread towards
  theirs. Between real steps the mean is shifted by one step (the plan made at t, less
  its first action, starts the search at t + 1) -- the warm start.

With one lane the draws are those of a search without lanes (the same generator calls in
the same order), so a training run's plans do not depend on how evaluation is batched.
"""

from __future__ import annotations

import abc

import torch


class Planner(abc.ABC):
    """An optimiser over action sequences, as MPC's search (``mpc.agent``) uses it."""

    # True: each lane keeps its plan (``mean`` and ``std``, one row per lane) from one real
    # step to the next, the warm start a caller may carry across calls (``robot.policy``)
    keeps_plan: bool = False

    @abc.abstractmethod
    def reset(self, lanes: int = 1) -> None:
        """``lanes`` new searches (trials): nothing carries over from the last ones."""

    @abc.abstractmethod
    def plan(self, score, lanes=None) -> torch.Tensor:
        """The best sequence found in each lane: (lanes, horizon, action_dim)."""


class RandomShooting(Planner):
    """Best of ``candidates`` uniformly random sequences."""

    def __init__(self, horizon: int, action_dim: int, *, candidates: int = 500,
                 generator: torch.Generator | None = None, device="cpu"):
        if horizon < 1 or candidates < 1:
            raise ValueError(f"horizon and candidates must be >= 1, got {horizon}, {candidates}")
        self.horizon, self.action_dim, self.candidates = horizon, action_dim, candidates
        self.generator, self.device = generator, torch.device(device)
        self.reset()

    def reset(self, lanes: int = 1) -> None:
        """New trials: nothing carries over (random shooting keeps no state)."""
        self.lanes = lanes

    def plan(self, score, lanes=None) -> torch.Tensor:
        """The best sequence found in each lane: (lanes, horizon, action_dim); ``lanes``
        (indices) picks some of the lanes, all by default."""
        n_lanes = self.lanes if lanes is None else len(lanes)
        actions = torch.rand((n_lanes, self.candidates, self.horizon, self.action_dim),
                             generator=self.generator, device=self.device) * 2 - 1
        best = torch.argmax(score(actions), dim=1)
        return actions[torch.arange(n_lanes, device=self.device), best]


class CEM(Planner):
    """The cross-entropy method with a warm start shifted from the previous plan."""

    keeps_plan = True

    def __init__(self, horizon: int, action_dim: int, *, candidates: int = 500,
                 iterations: int = 5, elite_fraction: float = 0.1, smoothing: float = 0.1,
                 initial_std: float = 0.5, min_std: float = 0.05,
                 generator: torch.Generator | None = None, device="cpu"):
        if horizon < 1 or candidates < 2 or iterations < 1:
            raise ValueError("need horizon >= 1, candidates >= 2, iterations >= 1")
        if not 0 < elite_fraction <= 1:
            raise ValueError(f"elite_fraction must lie in (0, 1], got {elite_fraction}")
        self.horizon, self.action_dim, self.candidates = horizon, action_dim, candidates
        self.iterations, self.smoothing = iterations, smoothing
        self.n_elites = max(2, int(round(elite_fraction * candidates)))
        self.initial_std, self.min_std = initial_std, min_std
        self.generator, self.device = generator, torch.device(device)
        self.reset()

    def reset(self, lanes: int = 1) -> None:
        """New trials, one per lane: each search starts from zero mean, full spread."""
        self.mean = torch.zeros((lanes, self.horizon, self.action_dim), device=self.device)
        self.std = torch.full((lanes, self.horizon, self.action_dim), self.initial_std, device=self.device)
        self.history: list[float] = []  # mean std after each iteration (for tests and plots)

    def plan(self, score, lanes=None) -> torch.Tensor:
        """Refit each lane's Gaussian ``iterations`` times; return the best candidate each
        lane has seen, (lanes, horizon, action_dim), then shift the Gaussians' means for the
        next step. ``lanes`` (indices) picks some of the lanes, all by default."""
        picked = slice(None) if lanes is None else torch.as_tensor(lanes, device=self.device)
        mean, std = self.mean[picked], self.std[picked]
        n_lanes = len(mean)
        rows = torch.arange(n_lanes, device=self.device)
        best, best_score = mean.clone(), torch.full((n_lanes,), -float("inf"), device=self.device)
        self.history = []
        for _ in range(self.iterations):
            noise = torch.randn((n_lanes, self.candidates, self.horizon, self.action_dim),
                                generator=self.generator, device=self.device)
            actions = torch.clamp(mean[:, None] + std[:, None] * noise, -1.0, 1.0)
            scores = score(actions)
            top = torch.topk(scores, self.n_elites, dim=1).indices  # (lanes, elites)
            elites = actions[rows[:, None], top]  # (lanes, elites, horizon, action_dim)
            better = scores[rows, top[:, 0]] > best_score
            best = torch.where(better[:, None, None], actions[rows, top[:, 0]], best)
            best_score = torch.where(better, scores[rows, top[:, 0]], best_score)
            # move towards the elites' statistics (a little smoothing keeps it from collapsing)
            mean = self.smoothing * mean + (1 - self.smoothing) * elites.mean(dim=1)
            std = self.smoothing * std + (1 - self.smoothing) * elites.std(dim=1)
            std = torch.clamp(std, min=self.min_std)
            self.history.append(float(std.mean()))
        # warm start: the plan for t + 1 is this plan less its first step, padded with zeros
        self.mean[picked] = torch.cat([mean[:, 1:], torch.zeros_like(mean[:, :1])], dim=1)
        self.std[picked] = torch.cat([torch.clamp(std[:, 1:] * 2, max=self.initial_std),
                                      torch.full_like(std[:, :1], self.initial_std)], dim=1)
        return best
