"""Random tabular MDPs with a Gibbs policy, optimised on exact or forward-sampled statistics."""

from __future__ import annotations

import torch
from torch.func import grad_and_value

from pgn.envs.tabular import gibbs_observer, random_mdp
from pgn.estimators.exact_tabular import solve_chain, tabular
from pgn.estimators.forward import ForwardSampling
from pgn.policies.gibbs import GibbsPolicy
from pgn.seeds import generator
from pgn.steps.base import Evaluation
from pgn.tasks.task import Task


def tabular_task(env, problem_seed: int, init_seed: int) -> Task:
    mdp, features = random_mdp(
        env.n_states,
        env.n_actions,
        env.n_features,
        env.gamma,
        generator(problem_seed),
        branching=env.branching,
        reward_density=env.reward_density,
    )
    policy = GibbsPolicy(env.n_features)
    observe = gibbs_observer(features, mdp.legal)
    all_states = observe(torch.arange(mdp.n_states))
    initial = env.init_scale * torch.randn(
        env.n_features, generator=generator(init_seed), dtype=torch.float64
    )

    def objective(params: torch.Tensor) -> torch.Tensor:
        pi = policy.probabilities(params, all_states)
        return solve_chain(mdp.P, mdp.R, mdp.p1, mdp.gamma, pi)[0]

    def exact(params: torch.Tensor) -> float:
        return objective(params).item()

    def evaluate_exact(params, seed):
        gradient, value = grad_and_value(objective)(params)
        return Evaluation(value.item(), 0, gradient)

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
        evaluate=lambda params, seed: Evaluation(
            scorer.returns(params, generator(seed)).mean().item(), scorer.samples
        ),
        exact=exact,
    )
