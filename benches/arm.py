"""Exact linear-Gaussian inference for the arm (issues 4 and 7): one evaluation of U, its gradient
and H2 (and the full Hessian), how the cost grows with the horizon H and the number of links N, and
B instances batched into one tensor program against the same B evaluated one at a time."""

from __future__ import annotations

import torch

from benches.common import interleaved
from pgn.core.seeds import generator
from pgn.estimators.exact_gaussian import (
    LinearGaussianProblem,
    _sigma_points,
    compiled,
    expected_rewards,
    gaussian,
    gaussian_batch,
    marginals,
    reward_weighted_moments,
    reward_weighted_moments_pairwise,
)
from pgn.estimators.gaussian_marginals import objective
from pgn.policies import LinearGaussianPolicy
from pgn.tasks.arm import ArmEnvConfig, initial_policy, random_problem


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
    """U and its gradient by the torch program (autograd), as a line search's trial needs them."""
    leaf = params.detach().clone().requires_grad_(True)
    value = objective(problem, policy, leaf)
    return torch.autograd.grad(value.sum(), leaf)


def _torch_estimate(problem, policy, w):
    """An estimate by the torch program that the compiled pass replaced on the data path (its
    test oracle): marginals by doubling powers, the gradient by autograd, the pair moments by the
    numpy backward recursion, H2 and the Fisher from sigma points and per-sample Hessians."""
    leaf = w.detach().clone().requires_grad_(True)
    means, covs, loop = marginals(problem, policy, leaf)
    value = expected_rewards(problem, means, covs).sum(-1)
    (gradient,) = torch.autograd.grad(value, leaf)
    means, covs, loop = means.detach(), covs.detach(), loop.detach()
    points, weights = _sigma_points(*reward_weighted_moments(problem, means, covs, loop))
    h2 = torch.einsum("n,nij->ij", weights, policy.hessians(w, points[:, :6], points[:, 6:]))
    second = (covs[:, :6, :6] + means[:, :6, None] * means[:, None, :6]).sum(0)
    horizon = torch.tensor(float(problem.horizon), dtype=w.dtype)
    states, state_weights = _sigma_points(horizon, means[:, :6].sum(0), second)
    fisher = torch.einsum("n,nij->ij", state_weights, policy.fisher(w, states))
    return value, gradient, h2, fisher


ESTIMATE = frozenset({"h2", "d2", "fisher", "likelihood"})  # gaussian(with_hessian=False)


def batched(count: int) -> list[str]:
    """Instance-evaluations per second: the torch program one instance at a time (the reference),
    the torch program batched, and the compiled pass one at a time and batched, side by side."""
    env = ArmEnvConfig()
    problems = [random_problem(env, generator(i)) for i in range(count)]
    params = torch.stack([initial_policy(env, generator(1000 + i)) for i in range(count)])
    stacked = LinearGaussianProblem.stack(problems)
    policy = LinearGaussianPolicy(6, 3)
    pairs = list(zip(problems, params, strict=True))
    routes = {
        "U + gradient + H2 + Fisher (an estimate)": {
            "torch, one at a time": lambda: [_torch_estimate(p, policy, w) for p, w in pairs],
            "compiled, one at a time": lambda: [
                gaussian(p, w, with_hessian=False) for p, w in pairs
            ],
            "compiled, batched": lambda: gaussian_batch(stacked, params, needs=ESTIMATE),
        },
        "U + gradient (a line-search trial)": {
            "torch, one at a time": lambda: [_evaluate(p, policy, w) for p, w in pairs],
            "torch, batched": lambda: _evaluate(stacked, policy, params),
            "compiled, one at a time": lambda: [compiled(p, w) for p, w in pairs],
            "compiled, batched": lambda: compiled(stacked, params),
        },
        "U alone (a trial without slopes)": {
            "torch, one at a time": lambda: [objective(p, policy, w) for p, w in pairs],
            "compiled, batched": lambda: compiled(stacked, params, with_gradient=False),
        },
    }
    rows = [
        f"| B = {count} instances, H = 100, N = 3 | route | instance-evaluations/s "
        "| x torch one at a time |",
        "|---|---|---|---|",
    ]
    for name, cases in routes.items():
        seconds = interleaved(cases, repeats=3)
        reference = seconds["torch, one at a time"]
        for route, taken in seconds.items():
            rows.append(f"| {name} | {route} | {count / taken:,.0f} | {reference / taken:.1f}x |")
    return rows


def lanes(count: int, iterations: int) -> list[str]:
    """Training iterations per second on the arm: `count` runs one after another against one job
    of `count` lanes (the same runs, bit for bit), steepest ascent and approximate Newton."""
    import tempfile
    import time
    from pathlib import Path

    from hydra import compose, initialize_config_dir

    from pgn.trainer.cli import CONFIG_DIR
    from pgn.trainer.loop import train

    def config(*overrides):
        with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
            return compose("config", overrides=["progress=false", "tensorboard=false", *overrides])

    rows = [
        f"| arm_paper instances, {iterations} iterations | {count} runs one at a time "
        f"| one job of {count} lanes | speed-up |",
        "|---|---|---|---|",
    ]
    optimisers = {
        "steepest, interpolation": ["optimiser=steepest", "step.method=interpolation"],
        "approximate Newton, bisection, sigma fixed": [
            "optimiser=approximate_newton", "step.method=bisection", "env.noise=fixed"
        ],
    }  # fmt: skip
    for name, chosen in optimisers.items():
        common = ["experiment=arm_paper", f"iterations={iterations}", *chosen]
        with tempfile.TemporaryDirectory() as scratch:
            train(config(*common), Path(scratch) / "warm")  # compile and load once
            begun = time.perf_counter()
            for rep in range(count):
                train(config(*common, f"seeds.repetition={rep}"), Path(scratch) / f"alone{rep}")
            alone = time.perf_counter() - begun
            begun = time.perf_counter()
            train(config(*common, f"seeds.lanes={count}"), Path(scratch) / "lanes")
            together = time.perf_counter() - begun
        total = count * iterations
        rows.append(
            f"| {name} | {total / alone:,.0f} iterations/s | {total / together:,.0f} iterations/s "
            f"| {alone / together:.1f}x |"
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
