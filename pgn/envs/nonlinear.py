"""The 2-D nonlinear system of the paper's second experiment (supplement 6.8; Vlassis, Toussaint,
Kontes & Piperidis 2009), vectorised over N trajectories.

    s1' = s1 + 1 / (1 + exp(-u)) - 0.5 + kappa
    s2' = s2 - 0.1 s1' + kappa,                 kappa ~ N(0, 0.02^2)

One draw of kappa per step enters both components, as the supplement writes the same symbol in
both equations (and as the public ReLe library implements the task). Start: (0, 1) plus
N(0, 0.001^2) noise on each component. Reward: 1 when |s| <= 0.1, else 0, on the current state
before the transition. The supplement does not state the reward; this is the ReLe library's
implementation of the cited task. States are (N, 2) float64, actions (N,).

The policy observes (position, velocity) = (s2, s1): s1 integrates the control and s2 integrates
-0.1 s1, so s2 is the position. With a = w . (s2, s1) the objective is non-trivial on the whole of
the supplement's region w in [0, 60] x [-8, 0], with optima near (8, -3) as in ReLe; with
a = w . (s1, s2) it is zero almost everywhere there (we measured both).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class NonlinearSystem:
    noise: float = 0.02  # std of kappa
    start_noise: float = 0.001  # std of the start state's noise
    radius: float = 0.1  # the reward's ball around the origin

    def reset(self, n: int, generator: torch.Generator) -> torch.Tensor:
        start = torch.tensor([0.0, 1.0], dtype=torch.float64)
        return start + self.start_noise * torch.randn(
            n, 2, generator=generator, dtype=torch.float64
        )

    def observe(self, states: torch.Tensor) -> torch.Tensor:
        """The policy's observation (position, velocity) = (s2, s1): (N, 2)."""
        return states.flip(1)

    def reward(self, states: torch.Tensor) -> torch.Tensor:
        return (states.norm(dim=1) <= self.radius).to(torch.float64)

    def step(self, states, actions, generator):
        kappa = self.noise * torch.randn(states.shape[0], generator=generator, dtype=torch.float64)
        first = states[:, 0] + torch.sigmoid(actions) - 0.5 + kappa
        second = states[:, 1] - 0.1 * first + kappa
        return torch.stack([first, second], 1), self.reward(states)
