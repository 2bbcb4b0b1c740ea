"""The EM objective Q(w, w_k) = E_{p_gamma(z; w_k) Q(z; w_k)}[log pi(a|s; w)] (supplement 6.3).

An estimator that keeps its samples (or, exactly, every state-action pair) hands this to the EM
direction. With the weights frozen at w_k its gradient and Hessian at w = w_k are grad U(w_k) and
H2(w_k) (paper-notes 4.6b), which is how one `torch.func.hessian` of a scalar replaces N
per-sample Hessians.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
from torch.func import grad, hessian

from pgn.linalg import safeguarded_solve
from pgn.policies.derivatives import weighted_sum
from pgn.policies.policy import Policy


@dataclass(frozen=True)
class WeightedLikelihood:
    """w -> sum_n weights_n log pi(a_n|s_n; w): N samples, weights (N,) >= 0."""

    policy: Policy
    obs: object
    actions: torch.Tensor
    weights: torch.Tensor
    _total: object = field(init=False, repr=False)

    def __post_init__(self):
        total = weighted_sum(self.policy.log_prob, self.obs, self.actions, self.weights)
        object.__setattr__(self, "_total", total)

    def __call__(self, params: torch.Tensor) -> torch.Tensor:
        return self._total(params)

    def gradient(self, params: torch.Tensor) -> torch.Tensor:
        return grad(self._total)(params)

    def hessian(self, params: torch.Tensor) -> torch.Tensor:
        return hessian(self._total)(params)

    def maximise(
        self, start: torch.Tensor, *, tolerance: float = 1e-12, max_iterations: int = 100
    ) -> tuple[torch.Tensor, dict]:
        """The M-step argmax_w Q(w, w_k): the policy's closed form where it has one, otherwise
        damped Newton (concave for Gibbs) until the Newton decrement g.p/2 <= tolerance (1 + |Q|).
        """
        closed = self.policy.m_step(self.obs, self.actions, self.weights)
        if closed is not None:
            return closed, {"em_iterations": 0, "em_converged": True}
        params, value = start.clone(), self(start)
        for iteration in range(1, max_iterations + 1):
            g = self.gradient(params)
            p, _ = safeguarded_solve(-self.hessian(params), g, 1e-12)
            decrement = (g @ p).item()
            if decrement / 2 <= tolerance * (1 + abs(value.item())):
                return params, {"em_iterations": iteration - 1, "em_converged": True}
            step = 1.0
            while True:
                trial = params + step * p
                trial_value = self(trial)
                if trial_value >= value + 1e-4 * step * decrement or step < 1e-10:
                    break
                step /= 2
            params, value = trial, trial_value
        return params, {"em_iterations": max_iterations, "em_converged": False}
