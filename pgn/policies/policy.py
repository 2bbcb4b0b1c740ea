"""The policy interface: a pure per-sample log-density plus a batched sampler.

Subclasses must give `log_prob`, `sample` and `fisher`. `scores` and `hessians` default to
torch.func (pgn.policies.derivatives); a policy may override them with a closed form, which its
tests compare with the torch.func result. `m_step` is the closed-form EM M-step where one exists.
"""

from __future__ import annotations

import torch

from pgn.policies import derivatives


class Policy:
    n_params: int

    def log_prob(self, params: torch.Tensor, obs, action: torch.Tensor) -> torch.Tensor:
        """log pi(a|s; w) for ONE sample: (). Pure, so that vmap/grad apply."""
        raise NotImplementedError

    def sample(self, params: torch.Tensor, obs, generator: torch.Generator) -> torch.Tensor:
        """One action per observation in a batch of N: (N, ...)."""
        raise NotImplementedError

    def fisher(self, params: torch.Tensor, obs) -> torch.Tensor:
        """Per-state Fisher E_{a~pi(.|s)}[grad log pi grad^T log pi]: (N, d, d)."""
        raise NotImplementedError

    def scores(self, params: torch.Tensor, obs, actions: torch.Tensor) -> torch.Tensor:
        """grad_w log pi for a batch: (N, d)."""
        return derivatives.scores(self.log_prob, params, obs, actions)

    def hessians(self, params: torch.Tensor, obs, actions: torch.Tensor) -> torch.Tensor:
        """grad grad^T log pi for a batch: (N, d, d)."""
        return derivatives.hessians(self.log_prob, params, obs, actions)

    def m_step(self, obs, actions: torch.Tensor, weights: torch.Tensor) -> torch.Tensor | None:
        """argmax_w sum_n weights_n log pi(a_n|s_n; w) in closed form, or None if there is none."""
        return None

    def check_params(self, params: torch.Tensor) -> None:
        if not isinstance(params, torch.Tensor) or params.shape != (self.n_params,):
            shape = getattr(params, "shape", type(params).__name__)
            raise ValueError(
                f"{type(self).__name__} expects params of shape ({self.n_params},), got {shape}"
            )
