"""Generalised advantage estimation (Schulman et al. 2016) over a batch of steps.

A batch holds N sub-environments' T consecutive steps (N, T). Step t of sub-environment n went
from s_t to s'_t with reward r_t; V(s_t) and V(s'_t) are the critic's values. An episode ends
at a step that is `terminated` (s'_t is terminal: nothing follows, V = 0) or `truncated` (a time
limit cut it: the future is V(s'_t), bootstrapped). The step after an end is the sub-
environment's reset (Gymnasium's next-step autoreset), not a transition: `valid` is False there.
The batch's last step is cut as a truncation is, bootstrapped from V(s'_{T-1}).

    delta_t = r_t + gamma (1 - terminated_t) V(s'_t) - V(s_t)
    A_t     = delta_t + gamma lambda (1 - ended_t) A_{t+1}     (ended: terminated or truncated)
    R_t     = A_t + V(s_t)                                      the TD(lambda) return

With lambda = 1 and V = 0, A_t is the reward-to-go sum_{k >= 0} gamma^k r_{t+k} within the
episode; gamma^(t - t_0) A_t, t_0 the episode's first step, is then episodes.py's G_t (eq. (4)).
R_t = V + A = Q-hat(s_t, a_t), the sampled Q of eq. (4) and (9) with the critic's bootstrap.
"""

from __future__ import annotations

import torch


def gae(
    rewards: torch.Tensor,
    values: torch.Tensor,
    next_values: torch.Tensor,
    terminated: torch.Tensor,
    truncated: torch.Tensor,
    valid: torch.Tensor,
    gamma: float,
    lam: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """(A, R), each (N, T), 0 where not valid; inputs (N, T): float64 rewards and values,
    bool terminated, truncated and valid."""
    if not (0 < gamma <= 1 and 0 <= lam <= 1):
        raise ValueError(f"gae: need 0 < gamma <= 1 and 0 <= lambda <= 1, got {gamma}, {lam}")
    alive = (~terminated).to(rewards.dtype)
    goes_on = (~(terminated | truncated)).to(rewards.dtype)
    advantages = torch.zeros_like(rewards)
    running = torch.zeros_like(rewards[:, 0])
    for t in reversed(range(rewards.shape[1])):
        delta = rewards[:, t] + gamma * alive[:, t] * next_values[:, t] - values[:, t]
        running = torch.where(valid[:, t], delta + gamma * lam * goes_on[:, t] * running, 0.0)
        advantages[:, t] = running
    return advantages, torch.where(valid, advantages + values, 0.0)
