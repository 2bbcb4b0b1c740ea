"""Shared fixtures: small random problems, all float64 and seeded (no global RNG).

absl.logging (imported by rliable, which pgn.experiments.aggregate's tests use) writes to the
sys.stderr of its import, pytest's capture, and closes that stream with its handler; a test that
runs Hydra in-process (logging.config.dictConfig closes every handler) then closes pytest's own
capture under it ("lost sys.stderr"). Bound to the process's stderr, which absl never closes,
it leaves pytest's streams alone.
"""

import sys

import absl.logging
import pytest
import torch

from pgn.core.seeds import generator
from pgn.envs.tabular import TabularMDP, random_mdp

absl.logging.get_absl_handler().python_handler.stream = sys.__stderr__


@pytest.fixture
def mdp_and_features():
    return random_mdp(7, 3, 4, 0.8, generator(11), branching=3, reward_density=0.4)


@pytest.fixture
def params():
    return torch.randn(4, generator=generator(12), dtype=torch.float64)


def single_action_recurrent_mdp(seed: int = 5):
    """A 5-state MDP whose state 0 (s*) has one legal action; every state can reach s*.
    Returns (mdp, features (5, 3, 4))."""
    g = generator(seed)
    S, A, d = 5, 3, 4
    P = torch.rand(S, A, S, generator=g, dtype=torch.float64) + 0.05
    P[:, :, 0] += 0.3  # return to s* often enough for short cycles
    P = P / P.sum(-1, keepdim=True)
    R = torch.rand(S, A, generator=g, dtype=torch.float64)
    legal = torch.ones(S, A, dtype=torch.bool)
    legal[0, 1:] = False
    p1 = torch.zeros(S, dtype=torch.float64)
    p1[0] = 1
    features = torch.randn(S, A, d, generator=g, dtype=torch.float64)
    return TabularMDP(P, R, p1, 0.9, legal=legal), features
