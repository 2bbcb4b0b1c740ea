"""The 2-D nonlinear system (supplement 6.8) with the perturbation policy, on forward-sampled
statistics (50 trajectories of 80 steps per iteration in the paper)."""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from pgn.core.seeds import generator
from pgn.core.standard_error import mean_and_stderr
from pgn.envs.nonlinear import NonlinearSystem
from pgn.estimators.forward import ForwardSampling
from pgn.policies.perturbation import PerturbationPolicy
from pgn.steps.base import sampled
from pgn.tasks.task import Task, TaskContext


@dataclass
class NonlinearEnvConfig:
    """env=nonlinear: the 2-D nonlinear system with the perturbation policy, forward sampling
    (supplement 6.8)."""

    name: str = "nonlinear"
    horizon: int = 80  # H
    n_trajectories: int = 50  # forward-sampled trajectories per direction estimate
    evaluation_trajectories: int = 200  # per evaluate() call (step sets; unused by schedules)
    final_trajectories: int = 2000  # fresh trajectories that evaluate the final policy
    sigma_eps: float = 2.0  # std of the perturbation eps (not in the paper; EM steps scale with it)
    noise: float = 0.02  # std of kappa
    start_noise: float = 0.001  # std of the start state's noise around (0, 1)
    radius: float = 0.1  # reward 1 inside this ball around the origin
    w_low: list[float] = field(default_factory=lambda: [0.0, -8.0])  # w0 ~ U[w_low, w_high]
    w_high: list[float] = field(default_factory=lambda: [60.0, 0.0])


CONFIG = NonlinearEnvConfig
FINAL_SAMPLES = "final_trajectories"  # the key `pgn evaluate --episodes` sets


def check(env: NonlinearEnvConfig, cfg, checks) -> None:
    """env's ranges (pgn.trainer.config.Checks names the key that fails)."""
    checks.require("env.horizon", env.horizon >= 1, "must be >= 1")
    for key in ("n_trajectories", "evaluation_trajectories", "final_trajectories"):
        checks.require(f"env.{key}", getattr(env, key) >= 2, "must be >= 2")
    for key in ("sigma_eps", "noise", "radius"):
        checks.require(f"env.{key}", getattr(env, key) > 0, "must be > 0")
    checks.require("env.start_noise", env.start_noise >= 0, "must be >= 0")
    checks.require("env.w_low", len(env.w_low) == 2 and len(env.w_high) == 2, "2 values each")
    checks.sampled("nonlinear", "a schedule or step=step_set")


def system(env) -> tuple[NonlinearSystem, PerturbationPolicy]:
    return NonlinearSystem(env.noise, env.start_noise, env.radius), PerturbationPolicy(
        2, env.sigma_eps
    )


def task(env: NonlinearEnvConfig, context: TaskContext) -> Task:
    """w0 ~ U[w_low, w_high] per component ([0, 60] x [-8, 0] in the paper)."""
    plant, policy = system(env)

    def sampler(n: int) -> ForwardSampling:
        return ForwardSampling(plant, plant.observe, policy, env.horizon, n)

    direction, scorer, final = (
        sampler(env.n_trajectories),
        sampler(env.evaluation_trajectories),
        sampler(env.final_trajectories),
    )
    low = torch.tensor(env.w_low, dtype=torch.float64)
    high = torch.tensor(env.w_high, dtype=torch.float64)
    initial = low + (high - low) * torch.rand(
        2, generator=generator(context.init_seed), dtype=torch.float64
    )

    def evaluate(params, seed):
        return sampled(scorer.returns(params, generator(seed)), scorer.samples)

    def evaluate_final(params, seed):
        mean, stderr = mean_and_stderr(final.returns(params, generator(seed)))
        return {"objective": mean.item(), "objective_stderr": stderr.item()}

    return Task(
        initial=initial,
        estimate=lambda params, seed: direction(params, generator=generator(seed)),
        evaluate=evaluate,
        exact=None,
        final=evaluate_final,
    )
