"""The 2-D nonlinear system (supplement 6.8) with the perturbation policy, on forward-sampled
statistics (50 trajectories of 80 steps per iteration in the paper)."""

from __future__ import annotations

import torch

from pgn.envs.nonlinear import NonlinearSystem
from pgn.estimators.forward import ForwardSampling
from pgn.policies.perturbation import PerturbationPolicy
from pgn.seeds import generator
from pgn.steps.base import Evaluation
from pgn.tasks.task import Task


def system(env) -> tuple[NonlinearSystem, PerturbationPolicy]:
    return NonlinearSystem(env.noise, env.start_noise, env.radius), PerturbationPolicy(
        2, env.sigma_eps
    )


def nonlinear_task(env, init_seed: int) -> Task:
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
        2, generator=generator(init_seed), dtype=torch.float64
    )

    def evaluate(params, seed):
        return Evaluation(scorer.returns(params, generator(seed)).mean().item(), scorer.samples)

    def evaluate_final(params, seed):
        returns = final.returns(params, generator(seed))
        return {
            "objective": returns.mean().item(),
            "objective_stderr": (returns.std() / len(returns) ** 0.5).item(),
        }

    return Task(
        initial=initial,
        estimate=lambda params, seed: direction(params, generator=generator(seed)),
        evaluate=evaluate,
        exact=None,
        final=evaluate_final,
    )
