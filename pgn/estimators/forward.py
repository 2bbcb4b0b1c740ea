"""Finite-horizon forward sampling (paper-notes 6.2; the nonlinear experiment, supplement 6.8).

From N trajectories of H steps, with discounted rewards r_t = gamma^(t-1) R(z_t) and reward-to-go
G_t = sum_{t' >= t} r_t', the per-trajectory contributions are
    objective  sum_t r_t                                   (eq. (1), truncated at H)
    gradient   sum_t G_t grad log pi_t                      (eq. (4))
    h2         sum_t G_t grad grad^T log pi_t               (eq. (9))
    h1         sum_t G_t grad log pi_t grad^T log pi_t      (H1', paper-notes 3.3)
    fisher     sum_t gamma^(t-1) F(s_t), F the policy's per-state Fisher
    hessian    h2 + sum_t r_t c_t c_t^T, c_t = sum_{tau <= t} grad log pi_tau   (H1 + H2, eq. (5))
and each estimate is their mean over trajectories, with standard error std / sqrt(N).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from pgn.core.standard_error import mean_and_stderr
from pgn.core.statistics import Statistics
from pgn.estimators.likelihood import WeightedLikelihood
from pgn.policies.policy import Policy

_CHUNK_ELEMENTS = 1 << 22  # bounds the (n, H, d, d) per-sample Hessian block of one chunk


def _stack(items: list, dim: int):
    if isinstance(items[0], tuple):
        return tuple(torch.stack(parts, dim) for parts in zip(*items, strict=True))
    return torch.stack(items, dim)


def _rows(obs, rows: slice):
    """Trajectories `rows` of (N, H, ...) observations, flattened to (n H, ...)."""
    if isinstance(obs, tuple):
        return tuple(_rows(part, rows) for part in obs)
    return obs[rows].reshape(-1, *obs.shape[2:])


@dataclass(frozen=True)
class ForwardSampling:
    """env.reset(n, generator) -> states; env.step(states, actions, generator) -> (states, (n,)
    rewards); observe(states) -> policy observations."""

    env: object
    observe: Callable
    policy: Policy
    horizon: int
    n_trajectories: int
    gamma: float = 1.0

    def __post_init__(self):
        if self.horizon < 1:
            raise ValueError(f"ForwardSampling: horizon must be >= 1, got {self.horizon}")
        if self.n_trajectories < 2:
            raise ValueError(
                f"ForwardSampling: n_trajectories must be >= 2, got {self.n_trajectories}"
            )
        if not 0 < self.gamma <= 1:
            raise ValueError(f"ForwardSampling: gamma must lie in (0, 1], got {self.gamma}")

    @property
    def samples(self) -> int:
        """State-action samples one call draws: N H."""
        return self.n_trajectories * self.horizon

    def rollout(self, params: torch.Tensor, generator: torch.Generator):
        """Returns obs (N, H, ...), actions (N, H, ...), rewards (N, H)."""
        states = self.env.reset(self.n_trajectories, generator)
        obs, actions, rewards = [], [], []
        for _ in range(self.horizon):
            o = self.observe(states)
            a = self.policy.sample(params, o, generator)
            states, r = self.env.step(states, a, generator)
            obs.append(o), actions.append(a), rewards.append(r)
        return _stack(obs, 1), torch.stack(actions, 1), torch.stack(rewards, 1)

    def returns(self, params: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """Discounted return of each of N fresh trajectories: (N,)."""
        rewards = self.rollout(params, generator)[2]
        return rewards @ self.gamma ** torch.arange(self.horizon, dtype=torch.float64)

    def __call__(self, params: torch.Tensor, *, generator: torch.Generator) -> Statistics:
        self.policy.check_params(params)
        N, H, d = self.n_trajectories, self.horizon, self.policy.n_params
        obs, actions, rewards = self.rollout(params, generator)
        discount = self.gamma ** torch.arange(H, dtype=torch.float64)
        r = rewards * discount  # (N, H)
        to_go = r.flip(1).cumsum(1).flip(1)  # (N, H)
        per = {k: [] for k in ("gradient", "h2", "fisher", "hessian", "h1")}
        chunk = max(1, _CHUNK_ELEMENTS // (H * d * d))
        for start in range(0, N, chunk):
            rows = slice(start, min(N, start + chunk))
            o, a = _rows(obs, rows), actions[rows].reshape(-1, *actions.shape[2:])
            n = a.shape[0] // H
            score = self.policy.scores(params, o, a).reshape(n, H, d)
            hess = self.policy.hessians(params, o, a).reshape(n, H, d, d)
            fisher = self.policy.fisher(params, o).reshape(n, H, d, d)
            h2 = torch.einsum("nt,ntij->nij", to_go[rows], hess)
            cum = score.cumsum(1)
            per["gradient"].append(torch.einsum("nt,ntd->nd", to_go[rows], score))
            per["h2"].append(h2)
            per["fisher"].append(torch.einsum("t,ntij->nij", discount, fisher))
            per["hessian"].append(h2 + torch.einsum("nt,nti,ntj->nij", r[rows], cum, cum))
            per["h1"].append(torch.einsum("nt,nti,ntj->nij", to_go[rows], score, score))
        per = {k: torch.cat(v) for k, v in per.items()}
        per["objective"] = r.sum(1)
        per["d2"] = torch.diagonal(per["h2"], dim1=1, dim2=2)
        means, errors = {}, {}
        for key, value in per.items():
            means[key], errors[key] = mean_and_stderr(value)
        likelihood = WeightedLikelihood(
            self.policy,
            _rows(obs, slice(None)),
            actions.reshape(-1, *actions.shape[2:]),
            to_go.reshape(-1) / N,
        )
        return Statistics(
            **means, stderr=Statistics(**errors), samples=N * H, likelihood=likelihood
        )
