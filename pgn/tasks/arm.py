"""The N-link arm experiment (supplement 6.7): random problem instances and initial policies, and
the Task that optimises them on exact statistics."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from pgn.core.seeds import generator
from pgn.envs.arm import double_integrator
from pgn.estimators.exact_gaussian import (
    LinearGaussianProblem,
    compiled,
    gaussian,
    gaussian_batch,
)
from pgn.policies.gaussian import LinearGaussianPolicy
from pgn.steps.base import Evaluation
from pgn.tasks.batch import Batch
from pgn.tasks.task import Task, TaskContext


@dataclass
class ArmEnvConfig:
    """env=arm: the feedback-linearised N-link arm with exact Gaussian inference (supplement
    6.7)."""

    name: str = "arm"
    links: int = 3  # N; the policy has N x 2N + N + 1 parameters (22 for N = 3)
    dt: float = 0.1  # time step of the zero-order-hold discretisation
    horizon: int = 100  # H
    initial_variance: float = 0.05  # initial-state covariance entries ~ U[0, this]
    transition_variance: float = 0.05  # transition-noise covariance entries ~ U[0, this]
    reward_variance: float = 0.1  # the Gaussian reward's covariance, times I
    noise: str = "learned"  # the policy's sigma: learned | fixed (at its initial value) | two_phase
    noise_release: int = 150  # two_phase: the first iteration at which sigma is learned


CONFIG = ArmEnvConfig
NOISE_PROTOCOLS = ("learned", "fixed", "two_phase")


def check(env: ArmEnvConfig, cfg, checks) -> None:
    """env's ranges (pgn.trainer.config.Checks names the key that fails)."""
    checks.require("env.links", 1 <= env.links <= 10, "must lie in [1, 10]")
    checks.require("env.dt", env.dt > 0, "must be > 0")
    checks.require("env.horizon", env.horizon >= 1, "must be >= 1")
    for key in ("initial_variance", "transition_variance", "reward_variance"):
        checks.require(f"env.{key}", getattr(env, key) > 0, "must be > 0")
    checks.require("env.noise", env.noise in NOISE_PROTOCOLS, f"one of {NOISE_PROTOCOLS}")
    checks.require("env.noise_release", env.noise_release >= 1, "must be >= 1")


f64 = torch.float64


def random_problem(env, g: torch.Generator) -> LinearGaussianProblem:
    """Initial and transition covariances diagonal with entries U[0, 0.05] (env.*_variance), the
    reward an unnormalised Gaussian on (q, q', a) with covariance env.reward_variance I around
    (q*, 0, 0), q*_i ~ U[pi/4, 3 pi/4]."""
    N = env.links
    A, B = double_integrator(N, env.dt)
    uniform = lambda n, high: high * torch.rand(n, generator=g, dtype=f64)  # noqa: E731
    initial = torch.diag(uniform(2 * N, env.initial_variance))
    noise = torch.diag(uniform(2 * N, env.transition_variance))
    angles = math.pi / 4 + uniform(N, math.pi / 2)
    target = torch.cat([angles, torch.zeros(2 * N, dtype=f64)])
    precision = torch.eye(3 * N, dtype=f64) / env.reward_variance
    return LinearGaussianProblem(A, B, initial, noise, target, precision, env.horizon)


def stable(kp: float, kd: float, dt: float) -> bool:
    """Is the link's closed loop under a = kp q + kd q' (zero-order hold) stable?"""
    loop = torch.tensor(
        [[1 + 0.5 * dt**2 * kp, dt + 0.5 * dt**2 * kd], [dt * kp, 1 + dt * kd]], dtype=f64
    )
    return torch.linalg.eigvals(loop).abs().max().item() < 1


def initial_policy(env, g: torch.Generator) -> torch.Tensor:
    """Supplement 6.7: m ~ U[-2, 2]; the noise parameter ~ U[1, 2], read as the standard
    deviation (rho = log sigma); K zero between links; each link's (position, velocity) gains
    drawn from [-400, 40] x [-50, 10] until that link's closed loop is stable."""
    N = env.links
    policy = LinearGaussianPolicy(2 * N, N)
    gain = torch.zeros(N, 2 * N, dtype=f64)
    for i in range(N):
        while True:
            kp = -400 + 440 * torch.rand((), generator=g, dtype=f64).item()
            kd = -50 + 60 * torch.rand((), generator=g, dtype=f64).item()
            if stable(kp, kd, env.dt):
                break
        gain[i, i], gain[i, N + i] = kp, kd
    offset = -2 + 4 * torch.rand(N, generator=g, dtype=f64)
    sigma = 1 + torch.rand((), generator=g, dtype=f64)
    return policy.flatten(gain, offset, torch.log(sigma))


def noise_frozen(env, iteration: int) -> torch.Tensor | None:
    """The noise protocol (env.noise): the index of rho = log sigma, the last parameter, while
    sigma is held at its initial value (always for `fixed`, before env.noise_release for
    `two_phase`), else None."""
    held = env.noise == "fixed" or (env.noise == "two_phase" and iteration < env.noise_release)
    rho = LinearGaussianPolicy(2 * env.links, env.links).n_params - 1
    return torch.tensor([rho]) if held else None


def task(env: ArmEnvConfig, context: TaskContext) -> Task:
    """A random instance and initial policy from the context's seeds; estimates compute the
    Hessian and H1' only if the direction reads them (Newton's, the Gauss-Newton methods')."""
    needs_hessian, needs_h1 = "hessian" in context.needs, "h1" in context.needs
    problem = random_problem(env, generator(context.problem_seed))

    def evaluate(params, seed):
        (evaluation,) = _evaluations(problem, params[None])
        return evaluation

    return Task(
        initial=initial_policy(env, generator(context.init_seed)),
        estimate=lambda params, seed: gaussian(
            problem, params, with_hessian=needs_hessian, with_h1=needs_h1
        ),
        evaluate=evaluate,
        exact=lambda params: evaluate(params, None).score,
        frozen=lambda iteration: noise_frozen(env, iteration),
        deterministic=True,
        instance=problem,
    )


def _evaluations(
    problem: LinearGaussianProblem, points: torch.Tensor, with_gradient: bool = True
) -> list[Evaluation]:
    """U and its gradient (or None) at each row of points (n, d) on the n instances of `problem`
    (batched, or one shared), from the compiled pass: gaussian()'s U, bit for bit. A non-finite
    value is returned, for the step rule to reject."""
    parts = compiled(problem, points, with_gradient=with_gradient, check=False)
    gradients = parts["gradient"] if with_gradient else [None] * len(points)
    return [Evaluation(u.item(), 0, g, 0.0) for u, g in zip(parts["U"], gradients, strict=True)]


def batch(tasks: list[Task], needs: frozenset, needs_slope: bool) -> Batch:
    """The lanes' arm instances in one compiled pass (gaussian_batch), computing only the
    curvatures the direction needs, and gradients at line-search trials only where the search
    uses slopes."""
    problems = LinearGaussianProblem.stack([task.instance for task in tasks])

    def estimate(lanes, params, seeds):
        return gaussian_batch(problems.rows(lanes), params, needs=needs)

    def evaluate(lanes, points, seeds):
        return _evaluations(problems.rows(lanes), points, with_gradient=needs_slope)

    return Batch(tuple(tasks), estimate, evaluate)
