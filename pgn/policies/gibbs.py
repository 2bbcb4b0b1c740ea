"""Gibbs (softmax) policy over per-state candidate feature vectors.

pi(a|s; w) = exp(w . phi(s, a)) / sum_{b legal} exp(w . phi(s, b)).
An observation is a pair (phi, legal): phi (A, d) float64, legal (A,) bool, batched as
(N, A, d) and (N, A). Every state must have at least one legal action.

Closed forms (paper-notes 5.1): grad log pi = phi_a - E_pi[phi];
grad grad^T log pi = -Cov_pi[phi], which does not depend on a and is also the per-state Fisher.
"""

from __future__ import annotations

import torch

from pgn.policies.policy import Policy


def _masked_logits(params: torch.Tensor, phi: torch.Tensor, legal: torch.Tensor) -> torch.Tensor:
    logits = phi @ params  # (..., A)
    return torch.where(legal, logits, torch.full_like(logits, -torch.inf))


class GibbsPolicy(Policy):
    def __init__(self, n_features: int):
        if n_features < 1:
            raise ValueError(f"GibbsPolicy needs n_features >= 1, got {n_features}")
        self.n_params = n_features

    def log_prob(self, params, obs, action):
        phi, legal = obs
        logits = _masked_logits(params, phi, legal)  # (A,)
        chosen = logits.gather(0, action.reshape(1)).squeeze(0)
        return chosen - torch.logsumexp(logits, 0)

    def probabilities(self, params, obs) -> torch.Tensor:
        """pi(.|s) for a batch: (N, A), exactly 0 on illegal actions."""
        phi, legal = obs
        return torch.softmax(_masked_logits(params, phi, legal), dim=-1)

    def sample(self, params, obs, generator):
        return torch.multinomial(self.probabilities(params, obs), 1, generator=generator)[:, 0]

    def _moments(self, params, obs):
        phi, _ = obs
        p = self.probabilities(params, obs)  # (N, A)
        mean = torch.einsum("na,nad->nd", p, phi)
        second = torch.einsum("na,nad,nae->nde", p, phi, phi)
        return phi, mean, second - mean[:, :, None] * mean[:, None, :]

    def scores(self, params, obs, actions):
        phi, legal = obs
        mean = torch.einsum("na,nad->nd", self.probabilities(params, obs), phi)
        chosen = phi[torch.arange(phi.shape[0]), actions]  # (N, d)
        return chosen - mean

    def hessians(self, params, obs, actions):
        return -self.fisher(params, obs)

    def fisher(self, params, obs):
        return self._moments(params, obs)[2]
