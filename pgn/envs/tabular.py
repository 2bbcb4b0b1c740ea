"""Finite MDPs: the exact test oracle, and a vectorised environment for the sampling estimators.

P[s, a, s'] transition probabilities, R[s, a] >= 0 rewards, p1[s] initial distribution,
0 <= gamma < 1, and legal[s, a] the actions available in each state (all by default). The rewards
are non-negative as the paper assumes (supplement 6.3): it makes Q >= 0 and H2 negative
semidefinite for log-concave policies.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

_TOL = 1e-9


def _as_float64(name: str, value) -> torch.Tensor:
    tensor = torch.as_tensor(value, dtype=torch.float64)
    if not torch.isfinite(tensor).all():
        raise ValueError(f"TabularMDP: {name} has non-finite entries")
    return tensor


@dataclass(frozen=True, init=False)
class TabularMDP:
    P: torch.Tensor  # (S, A, S)
    R: torch.Tensor  # (S, A)
    p1: torch.Tensor  # (S,)
    gamma: float
    legal: torch.Tensor  # (S, A) bool

    def __init__(self, P, R, p1, gamma: float, legal=None):
        P, R, p1 = _as_float64("P", P), _as_float64("R", R), _as_float64("p1", p1)
        if P.ndim != 3 or P.shape[0] != P.shape[2]:
            raise ValueError(f"TabularMDP: P must have shape (S, A, S), got {tuple(P.shape)}")
        n_states, n_actions = P.shape[:2]
        if R.shape != (n_states, n_actions):
            raise ValueError(
                f"TabularMDP: R must have shape (S, A) = ({n_states}, {n_actions}), "
                f"got {tuple(R.shape)}"
            )
        if p1.shape != (n_states,):
            raise ValueError(f"TabularMDP: p1 must have shape ({n_states},), got {tuple(p1.shape)}")
        if (P < 0).any():
            s, a, t = (P < 0).nonzero()[0].tolist()
            raise ValueError(f"TabularMDP: P[{s}, {a}, {t}] = {P[s, a, t].item()} is negative")
        rows = P.sum(-1)
        bad = (rows - 1).abs() > _TOL
        if bad.any():
            s, a = bad.nonzero()[0].tolist()
            raise ValueError(f"TabularMDP: P[{s}, {a}, :] sums to {rows[s, a].item()}, not 1")
        if (R < 0).any():
            s, a = (R < 0).nonzero()[0].tolist()
            raise ValueError(
                f"TabularMDP: R[{s}, {a}] = {R[s, a].item()} is negative; the paper's EM bound "
                "and H2's definiteness need R >= 0 (add a constant to R)"
            )
        if (p1 < 0).any() or abs(p1.sum().item() - 1) > _TOL:
            raise ValueError(
                f"TabularMDP: p1 must be a distribution, got sum {p1.sum().item()} "
                f"and minimum {p1.min().item()}"
            )
        if not 0 <= gamma < 1:
            raise ValueError(f"TabularMDP: gamma must lie in [0, 1), got {gamma}")
        legal = (
            torch.ones(n_states, n_actions, dtype=torch.bool)
            if legal is None
            else torch.as_tensor(legal, dtype=torch.bool)
        )
        if legal.shape != (n_states, n_actions):
            raise ValueError(
                f"TabularMDP: legal must have shape ({n_states}, {n_actions}), "
                f"got {tuple(legal.shape)}"
            )
        if not legal.any(1).all():
            s = (~legal.any(1)).nonzero()[0].item()
            raise ValueError(f"TabularMDP: state {s} has no legal action")
        for name, value in zip(
            ("P", "R", "p1", "gamma", "legal"), (P, R, p1, float(gamma), legal), strict=True
        ):
            object.__setattr__(self, name, value)

    @property
    def n_states(self) -> int:
        return self.P.shape[0]

    @property
    def n_actions(self) -> int:
        return self.P.shape[1]

    def reset(self, n: int, generator: torch.Generator) -> torch.Tensor:
        """n initial states drawn from p1: (n,) long."""
        return torch.multinomial(self.p1.expand(n, -1), 1, replacement=True, generator=generator)[
            :, 0
        ]

    def step(self, states, actions, generator):
        """One transition: states, actions (N,) long -> (next states (N,) long, rewards (N,))."""
        next_states = torch.multinomial(self.P[states, actions], 1, generator=generator)[:, 0]
        return next_states, self.R[states, actions]


def gibbs_observer(features: torch.Tensor, legal: torch.Tensor):
    """GibbsPolicy observations of tabular states: states (N,) -> (phi (N, A, d), legal (N, A))."""

    def observe(states: torch.Tensor):
        return features[states], legal[states]

    return observe


def random_mdp(
    n_states: int,
    n_actions: int,
    n_features: int,
    gamma: float,
    generator: torch.Generator,
    *,
    branching: int = 3,
    reward_density: float = 0.2,
) -> tuple[TabularMDP, torch.Tensor]:
    """A random sparse MDP and Gibbs features: (mdp, features (S, A, d)).

    Each (s, a) moves to `branching` random successors with Dirichlet(1) probabilities; a fraction
    `reward_density` of the pairs pays U[0, 1], the rest 0; features are standard normal.
    """
    if not 1 <= branching <= n_states:
        raise ValueError(f"random_mdp: branching must lie in [1, {n_states}], got {branching}")
    if not 0 < reward_density <= 1:
        raise ValueError(f"random_mdp: reward_density must lie in (0, 1], got {reward_density}")
    f64 = torch.float64
    P = torch.zeros(n_states, n_actions, n_states, dtype=f64)
    for s in range(n_states):
        for a in range(n_actions):
            succ = torch.randperm(n_states, generator=generator)[:branching]
            w = -torch.log(torch.rand(branching, generator=generator, dtype=f64))
            P[s, a, succ] = w / w.sum()
    paid = torch.rand(n_states, n_actions, generator=generator, dtype=f64) < reward_density
    R = torch.rand(n_states, n_actions, generator=generator, dtype=f64) * paid
    p1 = torch.full((n_states,), 1.0 / n_states, dtype=f64)
    features = torch.randn(n_states, n_actions, n_features, generator=generator, dtype=f64)
    return TabularMDP(P, R, p1, gamma), features
