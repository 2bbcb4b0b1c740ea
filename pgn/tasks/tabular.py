"""Random tabular MDPs with a Gibbs policy, optimised on exact or forward-sampled statistics."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch.func import grad_and_value

from pgn.core.seeds import generator
from pgn.envs.tabular import gibbs_observer, random_mdp
from pgn.estimators.exact_tabular import solve_chain, tabular
from pgn.estimators.forward import ForwardSampling
from pgn.policies.gibbs import GibbsPolicy
from pgn.steps.base import Evaluation, sampled
from pgn.tasks.task import Task, TaskContext


@dataclass
class TabularEnvConfig:
    """env=tabular: a random sparse tabular MDP with a Gibbs policy
    (pgn.envs.tabular.random_mdp)."""

    name: str = "tabular"
    n_states: int = 12  # S
    n_actions: int = 4  # A
    n_features: int = 6  # d, the Gibbs policy's parameters
    gamma: float = 0.9  # discount, in [0, 1)
    branching: int = 3  # successors per (s, a)
    reward_density: float = 0.25  # fraction of (s, a) pairs that pay U[0, 1]
    estimator: str = "exact"  # exact | forward
    horizon: int = 60  # forward sampling: trajectory length (gamma^H truncation)
    n_trajectories: int = 100  # forward sampling: trajectories per direction estimate
    evaluation_trajectories: int = 200  # forward sampling: trajectories per step-set score
    init_scale: float = 0.5  # w0 ~ N(0, init_scale^2 I)


CONFIG = TabularEnvConfig


def check(env: TabularEnvConfig, cfg, checks) -> None:
    """env's ranges (pgn.trainer.config.Checks names the key that fails)."""
    checks.require("env.n_states", env.n_states >= 2, "must be >= 2")
    checks.require("env.n_actions", env.n_actions >= 2, "must be >= 2")
    checks.require("env.n_features", env.n_features >= 1, "must be >= 1")
    S, A, d = env.n_states, env.n_actions, env.n_features
    checks.fits("env.n_states", 8 * S * A * S / 2**30, "the dense transitions (S x A x S float64)")
    checks.fits(
        "env.n_features" if d * d >= S else "env.n_states",
        8 * S * A * d * d / 2**30,
        "the exact statistics' per-(state, action) Hessians (S x A x d x d float64)",
    )
    checks.require("env.gamma", 0 <= env.gamma < 1, "must lie in [0, 1)")
    checks.require("env.branching", 1 <= env.branching <= env.n_states, "in [1, env.n_states]")
    checks.require("env.reward_density", 0 < env.reward_density <= 1, "must lie in (0, 1]")
    checks.require("env.estimator", env.estimator in ("exact", "forward"), "exact or forward")
    checks.require("env.horizon", env.horizon >= 1, "must be >= 1")
    checks.require("env.n_trajectories", env.n_trajectories >= 2, "must be >= 2")
    checks.require("env.evaluation_trajectories", env.evaluation_trajectories >= 2, ">= 2")
    checks.require("env.init_scale", env.init_scale >= 0, "must be >= 0")
    if cfg.step.name == "line_search" and env.estimator != "exact":
        checks.fail(
            "step.name",
            cfg.step.name,
            "a line search needs a deterministic objective "
            "(env.estimator=exact); use step=step_set for sampled estimates",
        )


def task(env: TabularEnvConfig, context: TaskContext) -> Task:
    mdp, features = random_mdp(
        env.n_states,
        env.n_actions,
        env.n_features,
        env.gamma,
        generator(context.problem_seed),
        branching=env.branching,
        reward_density=env.reward_density,
    )
    policy = GibbsPolicy(env.n_features)
    observe = gibbs_observer(features, mdp.legal)
    all_states = observe(torch.arange(mdp.n_states))
    initial = env.init_scale * torch.randn(
        env.n_features, generator=generator(context.init_seed), dtype=torch.float64
    )

    def objective(params: torch.Tensor) -> torch.Tensor:
        pi = policy.probabilities(params, all_states)
        return solve_chain(mdp.P, mdp.R, mdp.p1, mdp.gamma, pi)[0]

    def exact(params: torch.Tensor) -> float:
        return objective(params).item()

    def evaluate_exact(params, seed):
        gradient, value = grad_and_value(objective)(params)
        return Evaluation(value.item(), 0, gradient, 0.0)

    if env.estimator == "exact":
        return Task(
            initial=initial,
            estimate=lambda params, seed: tabular(mdp, features, params),
            evaluate=evaluate_exact,
            exact=exact,
        )
    sampler = ForwardSampling(mdp, observe, policy, env.horizon, env.n_trajectories, mdp.gamma)
    scorer = ForwardSampling(
        mdp, observe, policy, env.horizon, env.evaluation_trajectories, mdp.gamma
    )
    return Task(
        initial=initial,
        estimate=lambda params, seed: sampler(params, generator=generator(seed)),
        evaluate=lambda params, seed: sampled(
            scorer.returns(params, generator(seed)), scorer.samples
        ),
        exact=exact,
    )
