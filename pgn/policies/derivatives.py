"""Per-sample derivatives of log pi with torch.func.

`log_prob(params, obs, action) -> ()` is a pure per-sample function; `obs` is a tensor or a tuple
of tensors. Every helper here batches it over a leading axis N of `obs` and `action` with `vmap`.
Measured costs are in BENCHMARKS.md: `jacrev(jacrev)` beats `hessian` (forward-over-reverse) by
about 5x for Gibbs policies, and one Hessian of a weighted sum beats N per-sample Hessians.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch.func import grad, hessian, jacrev, jvp, vmap

LogProb = Callable[..., torch.Tensor]

CHUNK = 2048  # vmap chunk: bounds memory (unchunked per-sample Hessians peaked at 8.5 GB at 1e6)


def scores(log_prob: LogProb, params, obs, actions) -> torch.Tensor:
    """grad_w log pi(a_n|s_n; w) for every sample: (N, d)."""
    return vmap(grad(log_prob), in_dims=(None, 0, 0), chunk_size=CHUNK)(params, obs, actions)


def hessians(log_prob: LogProb, params, obs, actions) -> torch.Tensor:
    """grad grad^T log pi(a_n|s_n; w) for every sample: (N, d, d), by reverse-over-reverse."""
    per_sample = jacrev(jacrev(log_prob))
    return vmap(per_sample, in_dims=(None, 0, 0), chunk_size=CHUNK)(params, obs, actions)


def hessians_forward_over_reverse(log_prob: LogProb, params, obs, actions) -> torch.Tensor:
    """The same (N, d, d) as `hessians`, by `torch.func.hessian`; kept for the benchmark."""
    per_sample = hessian(log_prob)
    return vmap(per_sample, in_dims=(None, 0, 0), chunk_size=CHUNK)(params, obs, actions)


def weighted_sum(log_prob: LogProb, obs, actions, weights: torch.Tensor):
    """w -> sum_n weights_n log pi(a_n|s_n; w): the EM objective Q(w, w_k) of eq. (11) when the
    weights are p_gamma Q (exact) or reward-to-go (sampled), frozen at w_k."""
    batched = vmap(log_prob, in_dims=(None, 0, 0), chunk_size=CHUNK)

    def total(params: torch.Tensor) -> torch.Tensor:
        return (weights * batched(params, obs, actions)).sum()

    return total


def hvp(f: Callable[[torch.Tensor], torch.Tensor], params, vector) -> torch.Tensor:
    """Hessian-vector product of a scalar f at params: (d,), by forward-over-reverse jvp."""
    return jvp(grad(f), (params,), (vector,))[1]
