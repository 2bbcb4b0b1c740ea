"""Episodic forward sampling for any TorchPolicy on a vector of environments (issue 10): the
paper's estimators weighted by the discounted reward-to-go, over episodes of different lengths
(done masks), with H2 and the Fisher as matrix-vector products (no d x d matrix is formed).

From N episodes of at most T steps, with m_{n,t} = 1 while episode n runs (0 after its end),
r_{n,t} = gamma^t (R_{n,t} + offset) m_{n,t} and the reward-to-go G_{n,t} = sum_{t' >= t} r_{n,t'}:
    objective  (1/N) sum_n sum_t r_{n,t}                                      eq. (1)
    weights    c_{n,t} = m_{n,t} (G_{n,t} - b_t) / N, with b_t = 0 (baseline "none") or the mean
               of G_{., t} over the episodes running at t (baseline "mean")
    gradient   sum_{n,t} c_{n,t} grad log pi(a_{n,t} | s_{n,t})                 eq. (4)
    H2 v       sum_{n,t} c_{n,t} grad grad^T log pi(a_{n,t} | s_{n,t}) v         eq. (9)
    G v        sum_{n,t} m_{n,t} gamma^t F(s_{n,t}) v / N, F the policy's Fisher (Kakade 2002)
    K v        sum_{n,t} m_{n,t} F(s_{n,t}) v / M, M = sum m: the mean per-state KL's Hessian
The gradient's standard error is that of the N per-episode sums; the products are
TorchPolicy.likelihood_hvp and fisher_vector_product over the steps that are part of an episode.

The paper's theory (H2 negative semidefinite for log-concave policies, approximate Newton an
ascent method) needs c >= 0, that is rewards >= 0 and no baseline. pgn uses the weights as they
are: a negative reward or a baseline gives signed weights, and -H2 may then be indefinite (as it
may anyway for a network's log-likelihood). The conjugate-gradient directions stop at negative
curvature and log it (pgn.core.linalg.conjugate_gradient). `offset` shifts every reward, so that an
environment whose rewards are bounded below can have non-negative weights; it changes the
objective by offset times the expected discounted length of an episode.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch.func import grad, vmap

from pgn.core.seeds import generator
from pgn.core.standard_error import mean_and_stderr
from pgn.core.statistics import Statistics
from pgn.policies.torch_policy import TorchPolicy

BASELINES = ("none", "mean")


@dataclass(frozen=True)
class Episodes:
    """N episodes of at most T steps, padded after their ends: obs (N, T, *obs_shape) float64,
    actions (N, T) long or (N, T, n_a) float64, rewards (N, T) float64 (0 where mask is False),
    mask (N, T) bool (step t is part of episode n)."""

    obs: torch.Tensor
    actions: torch.Tensor
    rewards: torch.Tensor
    mask: torch.Tensor


def play(env, policy: TorchPolicy, params: torch.Tensor, seed: int, max_steps: int) -> Episodes:
    """One episode in each of env's N sub-environments (pgn.envs.gymnasium_env.GymnasiumVector),
    side by side, until every one has ended or max_steps steps have passed. `seed` spawns two
    streams (numpy SeedSequence): each sub-environment's reset seed, and the torch.Generator
    that samples the actions."""
    resets, actions_seed = np.random.SeedSequence(int(seed)).spawn(2)
    sampler = generator(int(actions_seed.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1)))
    observation = env.reset(resets.generate_state(env.num_envs).tolist())
    alive = torch.ones(env.num_envs, dtype=torch.bool)
    obs, actions, rewards, mask = [], [], [], []
    for _ in range(max_steps):
        action = policy.sample(params, observation, sampler)
        following, reward, ended = env.step(action)
        obs.append(observation), actions.append(action), mask.append(alive)
        rewards.append(torch.where(alive, reward, 0.0))
        alive = alive & ~ended
        observation = following
        if not alive.any():
            break
    stack = lambda items: torch.stack(items, 1)  # noqa: E731
    return Episodes(stack(obs), stack(actions), stack(rewards), stack(mask))


@dataclass(frozen=True)
class EpisodeSampling:
    """Statistics from the N episodes `play` gives (module docstring): objective, gradient and
    its standard error, h2_product and fisher_product."""

    env: object
    policy: TorchPolicy
    max_steps: int
    gamma: float = 0.99
    baseline: str = "none"
    offset: float = 0.0

    def __post_init__(self):
        if not 0 < self.gamma <= 1:
            raise ValueError(f"EpisodeSampling: gamma must lie in (0, 1], got {self.gamma}")
        if self.baseline not in BASELINES:
            raise ValueError(
                f"EpisodeSampling: baseline must be one of {BASELINES}, got {self.baseline!r}"
            )

    def weights(self, episodes: Episodes) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(r, c, f): discounted rewards r (N, T), the likelihood weights c (N, T) and the
        Fisher's weights f = m gamma^t / N (N, T) of the module docstring."""
        mask = episodes.mask.to(torch.float64)
        N, T = mask.shape
        discount = self.gamma ** torch.arange(T, dtype=torch.float64)
        r = discount * (episodes.rewards + self.offset) * mask
        to_go = r.flip(1).cumsum(1).flip(1)
        if self.baseline == "mean":
            running = mask.sum(0).clamp(min=1)
            to_go = to_go - (to_go * mask).sum(0) / running
        return r, mask * to_go / N, mask * discount / N

    def returns(self, params: torch.Tensor, seed: int) -> tuple[torch.Tensor, torch.Tensor, int]:
        """N fresh episodes' discounted returns (rewards shifted by offset) and undiscounted
        returns (the rewards as the environment gives them, what libraries report), (N,) each,
        and the state-action samples drawn."""
        episodes = play(self.env, self.policy, params, seed, self.max_steps)
        undiscounted = episodes.rewards.sum(1)
        return self.weights(episodes)[0].sum(1), undiscounted, int(episodes.mask.sum())

    def __call__(self, params: torch.Tensor, seed: int) -> Statistics:
        self.policy.check_params(params)
        episodes = play(self.env, self.policy, params, seed, self.max_steps)
        r, c, f = self.weights(episodes)
        N = r.shape[0]

        per_episode = vmap(grad(self.policy.weighted_log_likelihood), in_dims=(None, 0, 0, 0))(
            params, episodes.obs, episodes.actions, c * N
        )  # (N, d): each episode's sum, as if it were the only one
        gradient, gradient_error = mean_and_stderr(per_episode)
        objective, objective_error = mean_and_stderr(r.sum(1))
        running = episodes.mask.reshape(-1)
        obs = episodes.obs.reshape(-1, *episodes.obs.shape[2:])[running]
        actions = episodes.actions.reshape(-1, *episodes.actions.shape[2:])[running]
        c, f = c.reshape(-1)[running], f.reshape(-1)[running]
        uniform = torch.full_like(f, 1.0 / len(f))
        policy = self.policy

        return Statistics(
            objective=objective,
            gradient=gradient,
            stderr=Statistics(objective=objective_error, gradient=gradient_error),
            samples=int(running.sum()),
            info={
                "episode_length": episodes.mask.sum(1).to(torch.float64).mean().item(),
                "return": episodes.rewards.sum(1).mean().item(),
            },
            h2_product=lambda v: policy.likelihood_hvp(params, obs, actions, c, v),
            fisher_product=lambda v: policy.fisher_vector_product(params, obs, f, v),
            kl_product=lambda v: policy.fisher_vector_product(params, obs, uniform, v),
            h2_gn_product=lambda v: policy.likelihood_gn_product(params, obs, actions, c, v),
            surrogate=policy.surrogate(params, obs, actions, c),  # on these steps, none drawn
        )
