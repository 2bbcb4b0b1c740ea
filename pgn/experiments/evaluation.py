"""The final return every method of a comparison is scored by: fresh episodes of a policy,
their resets shared by all methods (pgn.experiments.compare, aggregate)."""

from __future__ import annotations

import numpy as np
import torch

from pgn.envs.gymnasium_env import GymnasiumVector


def episode_returns(act, env_id: str, seed: int, episodes: int, max_steps: int = 10_000):
    """Undiscounted returns (episodes,) of `act` (observations (N, ...) -> actions) on fresh
    episodes whose resets come from `seed`: the same episodes' starts for every method."""
    vector = GymnasiumVector(env_id, episodes, "sync")
    observation = vector.reset(np.random.SeedSequence(seed).generate_state(episodes).tolist())
    alive, total = (
        torch.ones(episodes, dtype=torch.bool),
        torch.zeros(episodes, dtype=torch.float64),
    )
    for _ in range(max_steps):
        observation, reward, ended = vector.step(act(observation))
        total += torch.where(alive, reward, 0.0)
        alive &= ~ended
        if not alive.any():
            break
    vector.close()
    return total.numpy()
