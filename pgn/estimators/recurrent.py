"""Recurrent-state estimator for average-reward MDPs (supplement 6.5, Algorithm 1; Marbach &
Tsitsiklis 2001).

Eligibility traces Phi1 (d,), Phi2 (d, d) and Psi (d, d) are reset whenever the chain is at the
recurrent state s* and otherwise accumulate grad log pi, grad grad^T log pi and grad log pi
grad^T log pi; the accumulators gain R_t Phi1, R_t Phi2 and R_t Psi (H1', paper-notes 3.3) at
every step. Memory is O(B d^2) for B chains, whatever the number of steps.

What it estimates. Split the chain into cycles that start at a visit to s*. Per cycle,
E[Delta1] = grad J and E[Delta2] = H2 of J(w) = E[total reward of one cycle], *without* the
policy's parameters at s* itself (the traces are zero there). So with no baseline, Delta / cycles
estimates the per-cycle gradient and H2 (exact values: pgn.estimators.exact_tabular.cycle): for
Tetris with s* the empty board, the gradient of the expected lines per game. The average-reward
gradient is grad eta = (grad J - eta grad E[T]) / E[T]; `baseline=True` replaces R_t by
R_t - eta_hat (the running average reward so far), whose per-cycle mean targets E[T] grad eta
(up to the O(1/steps) bias of the running average).

The Fisher is Kakade's: the sum over visited states of the policy's per-state Fisher, per cycle.
Cycles are counted from each chain's first visit to s*; the unfinished last cycle is dropped.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import torch

from pgn.core.statistics import Statistics
from pgn.policies.policy import Policy


class _Moments:
    """Running sum and sum of squares of per-cycle values of one shape."""

    def __init__(self, shape):
        self.total = torch.zeros(shape, dtype=torch.float64)
        self.squares = torch.zeros(shape, dtype=torch.float64)

    def add(self, values: torch.Tensor) -> None:  # values (k, *shape)
        self.total += values.sum(0)
        self.squares += (values**2).sum(0)

    def estimate(self, n: int):
        """(mean, stderr) of the n values added: pgn.core.standard_error's estimate, from running
        sums, since the per-cycle values (d x d each) are not kept."""
        mean = self.total / n
        variance = torch.clamp(self.squares / n - mean**2, min=0) * n / (n - 1)
        return mean, (variance / n).sqrt()


@dataclass(frozen=True)
class RecurrentState:
    """B chains in lock step until each has completed ceil(n_cycles / B) cycles."""

    env: object
    observe: Callable
    at_recurrent: Callable[[object], torch.Tensor]
    policy: Policy
    n_cycles: int
    n_chains: int = 64
    baseline: bool = False
    max_steps: int = 10_000_000

    def __post_init__(self):
        if self.n_cycles < 2:
            raise ValueError(f"RecurrentState: n_cycles must be >= 2, got {self.n_cycles}")
        if not 1 <= self.n_chains:
            raise ValueError(f"RecurrentState: n_chains must be >= 1, got {self.n_chains}")

    def __call__(self, params: torch.Tensor, *, generator: torch.Generator) -> Statistics:
        self.policy.check_params(params)
        B, d = self.n_chains, self.policy.n_params
        target = math.ceil(self.n_cycles / B)
        f64 = torch.float64
        phi1, phi2 = torch.zeros(B, d, dtype=f64), torch.zeros(B, d, d, dtype=f64)
        psi = torch.zeros(B, d, d, dtype=f64)
        cycle = {
            "gradient": torch.zeros(B, d, dtype=f64),
            "h2": torch.zeros(B, d, d, dtype=f64),
            "fisher": torch.zeros(B, d, d, dtype=f64),
            "h1": torch.zeros(B, d, d, dtype=f64),
            "objective": torch.zeros(B, dtype=f64),
        }
        moments = {k: _Moments(v.shape[1:]) for k, v in cycle.items()}
        done = torch.zeros(B, dtype=torch.long)
        steps = reward_sum = 0.0
        states = self.env.reset(B, generator)
        started = torch.zeros(B, dtype=torch.bool)
        for _ in range(self.max_steps):
            active = done < target
            if not active.any():
                break
            obs = self.observe(states)
            actions = self.policy.sample(params, obs, generator)
            at_star = self.at_recurrent(states)
            started |= at_star
            keep = (~at_star).to(f64)
            score = self.policy.scores(params, obs, actions)
            phi1 = keep[:, None] * (phi1 + score)
            psi = keep[:, None, None] * (psi + score[:, :, None] * score[:, None, :])
            phi2 = keep[:, None, None] * (phi2 + self.policy.hessians(params, obs, actions))
            states, rewards = self.env.step(states, actions, generator)
            live = (started & active).to(f64)
            steps += live.sum().item()
            reward_sum += (live * rewards).sum().item()
            baseline = reward_sum / max(steps, 1.0) if self.baseline else 0.0
            weight = live * (rewards - baseline)
            cycle["gradient"] += weight[:, None] * phi1
            cycle["h2"] += weight[:, None, None] * phi2
            cycle["h1"] += weight[:, None, None] * psi
            cycle["fisher"] += live[:, None, None] * self.policy.fisher(params, obs)
            cycle["objective"] += live * rewards
            closing = (live > 0) & self.at_recurrent(states)
            if closing.any():
                for key, value in cycle.items():
                    moments[key].add(value[closing])
                    value[closing] = 0
                done += closing.long()
        else:
            raise RuntimeError(
                f"RecurrentState: {self.max_steps} steps without completing {target} cycles per "
                "chain; is s* recurrent under this policy?"
            )
        return _statistics(moments, int(done.sum()), steps, reward_sum)


def _statistics(moments: dict, n: int, steps: float, reward_sum: float) -> Statistics:
    """The Statistics of n completed cycles' moments (d2 = diag(H2)), over `steps` steps."""
    means, errors = {}, {}
    for key, value in moments.items():
        means[key], errors[key] = value.estimate(n)
    for record in (means, errors):
        record["d2"] = torch.diagonal(record["h2"]).clone()
    info = {"cycles": n, "average_reward": reward_sum / steps, "cycle_length": steps / n}
    return Statistics(**means, stderr=Statistics(**errors), samples=int(steps), info=info)
