"""A learned state-value function V(s) for the step estimator (pgn.estimators.step_batches).

An MLP s -> V(s) (tanh hidden layers, float64, initial weights from its own seed: `init` as
pgn.policies.mlp's, orthogonal with gain 1 on its output as SB3's value head), fitted each
iteration to the batch's TD(lambda) returns R_t (pgn.estimators.advantages) by Adam (eps 1e-5)
on the mean squared error: `epochs` passes over the batch in shuffled minibatches, the shuffles
drawn from a torch.Generator seeded by the iteration's seed. The critic's weights and Adam's
moments are its `state`, written into the run's checkpoint, so a resumed run fits the same
critic as an uninterrupted one, bit for bit.
"""

from __future__ import annotations

import math

import torch

from pgn.core.seeds import generator
from pgn.policies.mlp import mlp


class Critic:
    def __init__(
        self,
        obs_shape: tuple[int, ...],
        hidden: list[int],
        lr: float,
        epochs: int,
        minibatch: int,
        init_seed: int,
        init: str = "uniform",
    ):
        if not (lr > 0 and epochs >= 1 and minibatch >= 1):
            raise ValueError(
                f"Critic: need lr > 0, epochs >= 1, minibatch >= 1; got {lr}, {epochs}, {minibatch}"
            )
        self.obs_shape, self.epochs, self.minibatch = tuple(obs_shape), epochs, minibatch
        network = mlp([math.prod(obs_shape), *hidden, 1], "tanh", init_seed, init, head_gain=1.0)
        self.module = torch.nn.Sequential(torch.nn.Flatten(), network)
        # eps 1e-5, as Stable-Baselines3's actor-critic policies set Adam's
        self.optimiser = torch.optim.Adam(self.module.parameters(), lr=lr, eps=1e-5)

    def values(self, obs: torch.Tensor) -> torch.Tensor:
        """V(s) for observations (..., *obs_shape): (...)."""
        lead = obs.shape[: obs.dim() - len(self.obs_shape)]
        with torch.no_grad():
            flat = self.module(obs.reshape(-1, *self.obs_shape))
        return flat.reshape(lead)

    def fit(
        self, obs: torch.Tensor, targets: torch.Tensor, seed: int, orders: list | None = None
    ) -> dict[str, float]:
        """Adam on mean (V(s) - target)^2 over obs (M, *obs_shape), targets (M,); returns the
        loss before and after. orders: each epoch's permutation of the M rows (epochs (M,) long
        tensors; default drawn from `seed`), for replaying another library's minibatches."""
        before = torch.mean((self.values(obs) - targets) ** 2).item()
        shuffle = generator(seed)
        if orders is not None and len(orders) != self.epochs:
            raise ValueError(f"Critic.fit: {len(orders)} orders for {self.epochs} epochs")
        for epoch in range(self.epochs):
            if orders is None:
                order = torch.randperm(len(targets), generator=shuffle)
            else:
                order = torch.as_tensor(orders[epoch])
            for first in range(0, len(targets), self.minibatch):
                rows = order[first : first + self.minibatch]
                predicted = self.module(obs[rows]).reshape(-1)
                loss = torch.mean((predicted - targets[rows]) ** 2)
                self.optimiser.zero_grad()
                loss.backward()
                self.optimiser.step()
        after = torch.mean((self.values(obs) - targets) ** 2).item()
        return {"critic_loss_before": before, "critic_loss_after": after}

    def state(self) -> dict:
        return {"module": self.module.state_dict(), "optimiser": self.optimiser.state_dict()}

    def restore(self, state: dict) -> None:
        self.module.load_state_dict(state["module"])
        self.optimiser.load_state_dict(state["optimiser"])
