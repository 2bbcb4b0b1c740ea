"""Per-sample log-policy Hessians: torch.func routes against the closed forms, and the one
Hessian of a weighted sum that the estimators use instead (issue 2, section 4)."""

from __future__ import annotations

import torch
from torch.func import jacrev

from benches.common import interleaved
from pgn.core.seeds import generator
from pgn.policies import GibbsPolicy, LinearGaussianPolicy, derivatives

f64 = torch.float64


def _gibbs(n: int):
    g = generator(0)
    policy = GibbsPolicy(22)
    phi = torch.randn(n, 34, 22, generator=g, dtype=f64)
    legal = torch.ones(n, 34, dtype=torch.bool)
    params = 0.1 * torch.randn(22, generator=g, dtype=f64)
    obs = (phi, legal)
    return policy, params, obs, policy.sample(params, obs, g)


def _gaussian(n: int):
    g = generator(0)
    policy = LinearGaussianPolicy(6, 3)
    params = 0.1 * torch.randn(22, generator=g, dtype=f64)
    obs = torch.randn(n, 6, generator=g, dtype=f64)
    return policy, params, obs, policy.sample(params, obs, g)


def _cases(policy, params, obs, actions) -> dict:
    weights = torch.rand(actions.shape[0], generator=generator(1), dtype=f64)
    total = derivatives.weighted_sum(policy.log_prob, obs, actions, weights)
    log_prob = policy.log_prob
    return {
        "closed form, per sample": lambda: policy.hessians(params, obs, actions),
        "vmap(jacrev(jacrev)), per sample": lambda: derivatives.hessians(
            log_prob, params, obs, actions
        ),
        "vmap(hessian), per sample": lambda: derivatives.hessians_forward_over_reverse(
            log_prob, params, obs, actions
        ),
        "jacrev(jacrev) of the weighted sum (H2 directly)": lambda: jacrev(jacrev(total))(params),
        "hessian of the weighted sum (H2 directly)": lambda: torch.func.hessian(total)(params),
    }


def run(n: int = 4000) -> list[str]:
    rows = [
        "| policy (22 parameters) | route | samples/s | time relative to the closed form |",
        "|---|---|---|---|",
    ]
    for name, make in (("Gibbs, 34 actions", _gibbs), ("linear Gaussian", _gaussian)):
        seconds = interleaved(_cases(*make(n)), repeats=3)
        base = seconds["closed form, per sample"]
        for route, s in seconds.items():
            rows.append(f"| {name} | {route} | {n / s:,.0f} | {s / base:.2f}x |")
    return rows
