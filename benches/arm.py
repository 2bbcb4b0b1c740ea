"""Exact linear-Gaussian inference for the arm (issue 4): one evaluation of U, its gradient and H2
(and the full Hessian), and how the cost grows with the horizon H and the number of links N."""

from __future__ import annotations

from benches.common import interleaved
from pgn.config import ArmEnvConfig
from pgn.estimators.exact_gaussian import (
    gaussian,
    marginals,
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
