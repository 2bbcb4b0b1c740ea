"""Parameter-perturbation policy of the nonlinear experiment (supplement 6.8, PoWER-style).

a = (w + eps)^T s with eps ~ N(0, sigma_eps^2 I), i.e. pi(a|s; w) = N(a; w^T s, sigma_eps^2 |s|^2).
log pi is quadratic in w: grad grad^T log pi = -s s^T / (sigma_eps^2 |s|^2), so EM's M-step is a
weighted least-squares problem and equals the approximate Newton step with alpha = 1 (paper-notes
4.6b). An observation is s (n,) with s != 0; an action is a scalar; batched (N, n) and (N,).
"""

from __future__ import annotations

import math

import torch

from pgn.policies.policy import Policy


class PerturbationPolicy(Policy):
    def __init__(self, n_params: int, sigma_eps: float):
        if n_params < 1:
            raise ValueError(f"PerturbationPolicy needs n_params >= 1, got {n_params}")
        if not sigma_eps > 0:
            raise ValueError(f"PerturbationPolicy needs sigma_eps > 0, got {sigma_eps}")
        self.n_params, self.sigma_eps = n_params, float(sigma_eps)

    def log_prob(self, params, obs, action):
        variance = self.sigma_eps**2 * (obs @ obs)
        residual = action - params @ obs
        return -0.5 * residual**2 / variance - 0.5 * torch.log(2 * math.pi * variance)

    def sample(self, params, obs, generator):
        eps = self.sigma_eps * torch.randn(obs.shape, generator=generator, dtype=obs.dtype)
        return ((params + eps) * obs).sum(1)

    def scores(self, params, obs, actions):
        variance = self.sigma_eps**2 * (obs * obs).sum(1)  # (N,)
        residual = actions - obs @ params
        return obs * (residual / variance)[:, None]

    def hessians(self, params, obs, actions):
        return -self.fisher(params, obs)

    def fisher(self, params, obs):
        variance = self.sigma_eps**2 * (obs * obs).sum(1)
        return obs[:, :, None] * obs[:, None, :] / variance[:, None, None]

    def m_step(self, obs, actions, weights):
        scaled = weights / (obs * obs).sum(1)  # weighted least squares with weights w / |s|^2
        gram = torch.einsum("n,ni,nj->ij", scaled, obs, obs)
        return torch.linalg.solve(gram, torch.einsum("n,ni,n->i", scaled, obs, actions))
