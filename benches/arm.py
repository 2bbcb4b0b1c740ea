"""Exact linear-Gaussian inference for the arm (issues 4 and 7): one evaluation of U, its gradient
and H2 (and the full Hessian), how the cost grows with the horizon H and the number of links N, and
B instances batched into one tensor program against the same B evaluated one at a time."""

from __future__ import annotations

import torch

from benches.common import interleaved
from pgn.config import ArmEnvConfig
from pgn.estimators.exact_gaussian import (
    LinearGaussianProblem,
    gaussian,
    gaussian_batch,
    marginals,
    objective,
    reward_weighted_moments,
    reward_weighted_moments_pairwise,
)
from pgn.policies import LinearGaussianPolicy
from pgn.seeds import generator
from pgn.tasks.arm import initial_policy, random_problem


def _instance(links: int, horizon: int):
    env = ArmEnvConfig(links=links, horizon=horizon)
    problem = random_problem(env, generator(0))
    return problem, initial_policy(env, generator(1)), LinearGaussianPolicy(2 * links, links)


def _cases(problem, w, policy) -> dict:
    parts = marginals(problem, policy, w)
    return {
        "statistics": lambda: gaussian(problem, w, with_hessian=False),
        "hessian": lambda: gaussian(problem, w, with_hessian=True),
        "recursion": lambda: reward_weighted_moments(problem, *parts),
        "pairwise": lambda: reward_weighted_moments_pairwise(problem, *parts),
    }


def _evaluate(problem, policy, params):
    """U and its gradient, as a line search's trial needs them."""
    leaf = params.detach().clone().requires_grad_(True)
    value = objective(problem, policy, leaf)
    return torch.autograd.grad(value.sum(), leaf)


def batched(count: int) -> list[str]:
    """Instance-evaluations per second, B instances batched against one at a time."""
    env = ArmEnvConfig()
    problems = [random_problem(env, generator(i)) for i in range(count)]
    params = torch.stack([initial_policy(env, generator(1000 + i)) for i in range(count)])
    stacked = LinearGaussianProblem.stack(problems)
    policy = LinearGaussianPolicy(6, 3)
    pairs = list(zip(problems, params, strict=True))
    routes = {
        "U + gradient + H2 + Fisher (an estimate)": (
            lambda: [gaussian(p, w, with_hessian=False) for p, w in pairs],
            lambda: gaussian_batch(stacked, params, with_hessian=False),
        ),
        "U + gradient (a line-search trial)": (
            lambda: [_evaluate(p, policy, w) for p, w in pairs],
            lambda: _evaluate(stacked, policy, params),
        ),
    }
    rows = [
        f"| B = {count} instances, H = 100, N = 3 | one at a time | batched | speed-up |",
        "|---|---|---|---|",
    ]
    for name, (alone, together) in routes.items():
        seconds = interleaved({"alone": alone, "together": together}, repeats=3)
        rate_alone, rate_together = count / seconds["alone"], count / seconds["together"]
        rows.append(
            f"| {name} | {rate_alone:,.0f} /s | {rate_together:,.0f} /s "
            f"| {rate_together / rate_alone:.2f}x |"
        )
    return rows


def run() -> list[str]:
    rows = [
        "| N links | H | parameters | U + gradient + H2 | with the full Hessian "
        "| pair moments, O(H) pass | pair moments, O(H^2) pairwise |",
        "|---|---|---|---|---|---|---|",
    ]
    for links, horizon in ((3, 25), (3, 50), (3, 100), (3, 200), (3, 400), (2, 100), (5, 100)):
        seconds = interleaved(_cases(*_instance(links, horizon)), repeats=5)
        rows.append(
            f"| {links} | {horizon} | {2 * links * links + links + 1} "
            f"| {seconds['statistics'] * 1e3:.1f} ms "
            f"| {seconds['hessian'] * 1e3:.0f} ms | {seconds['recursion'] * 1e3:.1f} ms "
            f"| {seconds['pairwise'] * 1e3:.1f} ms |"
        )
    return rows
