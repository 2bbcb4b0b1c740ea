"""A linear-Gaussian system with an unnormalised Gaussian reward, sampled: the arm problem
(pgn.estimators.gaussian_marginals.LinearGaussianProblem) as a vectorised environment, so the
sampling estimators can be checked against the exact ones. States (N, n_s), actions (N, n_a)."""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class LinearGaussianEnv:
    problem: object  # LinearGaussianProblem

    def _draw(self, covariance, n, generator):
        root = torch.linalg.cholesky(covariance + 1e-300 * torch.eye(covariance.shape[0]))
        noise = torch.randn(n, covariance.shape[0], generator=generator, dtype=covariance.dtype)
        return noise @ root.T

    def reset(self, n: int, generator: torch.Generator) -> torch.Tensor:
        return self._draw(self.problem.initial, n, generator)

    def reward(self, states, actions) -> torch.Tensor:
        gap = torch.cat([states, actions], 1) - self.problem.target
        return torch.exp(-0.5 * ((gap @ self.problem.precision) * gap).sum(1))

    def step(self, states, actions, generator):
        following = states @ self.problem.A.T + actions @ self.problem.B.T
        following = following + self._draw(self.problem.noise, states.shape[0], generator)
        return following, self.reward(states, actions)
