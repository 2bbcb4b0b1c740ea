"""The EM objective Q(w, w_k) = E_{p_gamma(z; w_k) Q(z; w_k)}[log pi(a|s; w)] (supplement 6.3).

An estimator that keeps its samples (or, exactly, every state-action pair) hands this to the EM
direction. With the weights frozen at w_k its gradient and Hessian at w = w_k are grad U(w_k) and
H2(w_k) (paper-notes 4.6b), which is how one `torch.func.hessian` of a scalar replaces N
per-sample Hessians.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
from torch.func import grad, jacrev

from pgn.core.linalg import safeguarded_solve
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
        # reverse-over-reverse: 2.2x faster than torch.func.hessian here (BENCHMARKS.md)
        return jacrev(jacrev(self._total))(params)

    def maximise(
        self, start: torch.Tensor, *, tolerance: float = 1e-18, max_iterations: int = 100
    ) -> tuple[torch.Tensor, dict]:
        """The M-step argmax_w Q(w, w_k): the policy's closed form where it has one, otherwise
        damped Newton (Q is concave for Gibbs) until the Newton decrement g.p/2 falls below
        tolerance (1 + |Q|), or until no step improves Q in floating point.
        """
        if not self.weights.sum() > 0:  # no reward was seen: Q(w, w_k) is flat, keep w_k
            return start.clone(), {"em_iterations": 0, "em_converged": False}
        closed = self.policy.m_step(self.obs, self.actions, self.weights)
        if closed is not None:
            return closed, {"em_iterations": 0, "em_converged": True}
        params, value = start.clone(), self(start)
        for iteration in range(max_iterations):
            g = self.gradient(params)
            p, _ = safeguarded_solve(-self.hessian(params), g, 1e-12)
            decrement = (g @ p).item()
            scale = 1 + abs(value.item())
            if decrement / 2 <= tolerance * scale:
                return params, {"em_iterations": iteration, "em_converged": True}
            step = 1.0
            while (trial_value := self(params + step * p)) < value + 1e-4 * step * decrement:
                step /= 2
                if step < 1e-12:  # no improvement left in floating point
                    converged = decrement / 2 <= 1e-12 * scale
                    return params, {"em_iterations": iteration, "em_converged": converged}
            params, value = params + step * p, trial_value
        return params, {"em_iterations": max_iterations, "em_converged": False}
