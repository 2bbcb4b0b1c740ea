"""TabularMDP validation and its vectorised sampling."""

import pytest
import torch

from pgn.core.seeds import generator
from pgn.envs.tabular import TabularMDP

f64 = torch.float64


def valid():
    P = torch.full((3, 2, 3), 1 / 3, dtype=f64)
    return P, torch.ones(3, 2, dtype=f64), torch.tensor([1.0, 0, 0], dtype=f64), 0.9


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda P, R, p1, g: (P[0], R, p1, g), r"P must have shape \(S, A, S\), got \(2, 3\)"),
        (lambda P, R, p1, g: (P, R[:2], p1, g), r"R must have shape .* got \(2, 2\)"),
        (lambda P, R, p1, g: (P, R, p1[:2], g), r"p1 must have shape \(3,\), got \(2,\)"),
        (lambda P, R, p1, g: (P * 2, R, p1, g), r"P\[0, 0, :\] sums to 2"),
        (lambda P, R, p1, g: (-P, R, p1, g), r"P\[0, 0, 0\] = -0.33.* is negative"),
        (lambda P, R, p1, g: (P, -R, p1, g), r"R\[0, 0\] = -1.0 is negative"),
        (lambda P, R, p1, g: (P, R, p1 * 0.5, g), "p1 must be a distribution, got sum 0.5"),
        (lambda P, R, p1, g: (P, R, p1, 1.0), r"gamma must lie in \[0, 1\), got 1.0"),
        (lambda P, R, p1, g: (P, R * float("nan"), p1, g), "R has non-finite entries"),
    ],
)
def test_invalid_arguments_are_named(change, message):
    with pytest.raises(ValueError, match=message):
        TabularMDP(*change(*valid()))


def test_state_without_legal_action_is_named():
    legal = torch.ones(3, 2, dtype=torch.bool)
    legal[2] = False
    with pytest.raises(ValueError, match="state 2 has no legal action"):
        TabularMDP(*valid(), legal=legal)


def test_step_samples_the_transition_law(mdp_and_features):
    mdp, _ = mdp_and_features
    n = 100_000
    states = torch.full((n,), 2)
    actions = torch.full((n,), 1)
    following, rewards = mdp.step(states, actions, generator(3))
    freq = torch.bincount(following, minlength=mdp.n_states) / n
    p = mdp.P[2, 1]
    assert ((freq - p).abs() <= 4 * torch.sqrt(p * (1 - p) / n) + 1e-12).all()
    assert (rewards == mdp.R[2, 1]).all()
    starts = torch.bincount(mdp.reset(n, generator(4)), minlength=mdp.n_states) / n
    assert ((starts - mdp.p1).abs() <= 4 * torch.sqrt(mdp.p1 * (1 - mdp.p1) / n) + 1e-12).all()
