"""Exact statistics of a Gibbs policy on a finite MDP: the test oracle (paper-notes 1-3).

With P_pi[s, s'] = sum_a pi(a|s) P[s, a, s'] and r_pi[s] = sum_a pi(a|s) R[s, a]:
    V = (I - gamma P_pi)^-1 r_pi,  Q = R + gamma P V,  U = p1 . V                  (eq. (1))
    d = p1^T (I - gamma P_pi)^-1, the unnormalised discounted occupancy (mass 1/(1 - gamma))
    gradient = sum_{s,a} d(s) pi(a|s) Q(s, a) grad log pi(a|s)                   (eq. (4))
    h2       = sum_{s,a} d(s) pi(a|s) Q(s, a) grad grad^T log pi(a|s)            (eq. (9))
    fisher   = sum_s d(s) sum_a pi(a|s) grad log pi grad^T log pi
    h1       = sum_{s,a} d(s) pi(a|s) Q(s, a) grad log pi grad^T log pi (H1', paper-notes 3.3)
`cross_terms` gives H12 = sum_{s,a} d(s) pi(a|s) grad log pi grad Q^T, so that the Hessian
decomposes as H = H1' + H2 + H12 + H12^T (the terms the Gauss-Newton methods drop).
    hessian  = torch.func.hessian of the exact U                                 (eq. (5))

`cycle` gives the same statistics of the expected total reward per regeneration cycle from a
recurrent state s*, the target of the recurrent-state estimator (supplement Algorithm 1).
"""

from __future__ import annotations

import torch
from torch.func import hessian, jacrev

from pgn.core.statistics import Statistics
from pgn.envs.tabular import TabularMDP, gibbs_observer
from pgn.estimators.likelihood import WeightedLikelihood
from pgn.policies.gibbs import GibbsPolicy


def _check(mdp: TabularMDP, features: torch.Tensor, params: torch.Tensor) -> None:
    expected = (mdp.n_states, mdp.n_actions)
    if features.ndim != 3 or tuple(features.shape[:2]) != expected:
        raise ValueError(
            f"features must have shape (S, A, d) with (S, A) = {expected}, "
            f"got {tuple(features.shape)}"
        )
    if params.shape != (features.shape[2],):
        raise ValueError(f"w must have shape ({features.shape[2]},), got {tuple(params.shape)}")


def solve_chain(P, R, p1, gamma, pi):
    """Values and occupancy of the chain under pi. Returns (U (), V (S,), Q (S, A), d (S,))."""
    P_pi = torch.einsum("sa,sat->st", pi, P)
    M = torch.eye(P.shape[0], dtype=P.dtype) - gamma * P_pi
    V = torch.linalg.solve(M, (pi * R).sum(1))
    d = torch.linalg.solve(M.T, p1)
    Q = R + gamma * torch.einsum("sat,t->sa", P, V)
    return p1 @ V, V, Q, d


def _statistics(P, R, p1, gamma, features, legal, params) -> Statistics:
    policy = GibbsPolicy(features.shape[2])
    S, A, _ = features.shape
    obs = gibbs_observer(features, legal)(torch.arange(S))

    def objective(w):
        return solve_chain(P, R, p1, gamma, policy.probabilities(w, obs))[0]

    pi = policy.probabilities(params, obs)  # (S, A)
    U, _, Q, d = solve_chain(P, R, p1, gamma, pi)
    states, actions = legal.nonzero(as_tuple=True)  # every legal pair once
    pair_obs = (features[states], legal[states])
    scores = policy.scores(params, pair_obs, actions)  # (n_pairs, d)
    weights = d[states] * pi[states, actions] * Q[states, actions]  # p_gamma(z) Q(z)
    state_fisher = policy.fisher(params, obs)  # (S, d, d); Gibbs: -hessian of log pi
    h2 = -torch.einsum("s,sij->ij", d * (pi * Q).sum(1), state_fisher)
    return Statistics(
        objective=U,
        gradient=weights @ scores,
        h2=h2,
        d2=torch.diagonal(h2).clone(),
        fisher=torch.einsum("s,sij->ij", d, state_fisher),
        hessian=hessian(objective)(params),
        h1=torch.einsum("n,ni,nj->ij", weights, scores, scores),
        likelihood=WeightedLikelihood(policy, pair_obs, actions, weights),
    )


def tabular(mdp: TabularMDP, features: torch.Tensor, w: torch.Tensor) -> Statistics:
    """Exact statistics of U(w) = p1 . V for a Gibbs policy with features[s, a, :] (S, A, d)."""
    features = torch.as_tensor(features, dtype=torch.float64)
    w = torch.as_tensor(w, dtype=torch.float64)
    _check(mdp, features, w)
    return _statistics(mdp.P, mdp.R, mdp.p1, mdp.gamma, features, mdp.legal, w)


def cross_terms(mdp: TabularMDP, features: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    """H12 = sum_{s,a} d(s) pi(a|s) grad log pi(a|s) grad Q(s, a)^T, grad Q the Jacobian of the
    exact Q(w) (torch.func.jacrev): (d, d)."""
    features = torch.as_tensor(features, dtype=torch.float64)
    w = torch.as_tensor(w, dtype=torch.float64)
    _check(mdp, features, w)
    policy = GibbsPolicy(features.shape[2])
    obs = gibbs_observer(features, mdp.legal)(torch.arange(mdp.n_states))

    def values(v):
        return solve_chain(mdp.P, mdp.R, mdp.p1, mdp.gamma, policy.probabilities(v, obs))[2]

    pi = policy.probabilities(w, obs)
    d = solve_chain(mdp.P, mdp.R, mdp.p1, mdp.gamma, pi)[3]
    s, a = mdp.legal.nonzero(as_tuple=True)
    scores = policy.scores(w, (features[s], mdp.legal[s]), a)
    return torch.einsum("n,ni,nj->ij", d[s] * pi[s, a], scores, jacrev(values)(w)[s, a])


def cycle(mdp: TabularMDP, features: torch.Tensor, w: torch.Tensor, recurrent: int) -> Statistics:
    """Exact statistics of J(w) = E[sum of rewards over one cycle s* -> ... -> next visit to s*],
    undiscounted, starting at s* = `recurrent`: the chain with every transition into s* cut
    (it must reach s* from every state under pi, else J is infinite)."""
    features = torch.as_tensor(features, dtype=torch.float64)
    w = torch.as_tensor(w, dtype=torch.float64)
    _check(mdp, features, w)
    if not 0 <= recurrent < mdp.n_states:
        raise ValueError(f"recurrent state must lie in [0, {mdp.n_states}), got {recurrent}")
    cut = mdp.P.clone()
    cut[:, :, recurrent] = 0
    start = torch.zeros(mdp.n_states, dtype=torch.float64)
    start[recurrent] = 1
    return _statistics(cut, mdp.R, start, 1.0, features, mdp.legal, w)


def average_reward(mdp: TabularMDP, features: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    """The long-run average reward eta(w) = mu_pi . r_pi of an ergodic chain: ()."""
    features = torch.as_tensor(features, dtype=torch.float64)
    policy = GibbsPolicy(features.shape[2])
    obs = gibbs_observer(features, mdp.legal)(torch.arange(mdp.n_states))
    pi = policy.probabilities(w, obs)
    P_pi = torch.einsum("sa,sat->st", pi, mdp.P)
    S = mdp.n_states
    # mu (I - P_pi) = 0 with sum(mu) = 1: replace one equation by the normalisation
    system = torch.cat(
        [(torch.eye(S, dtype=P_pi.dtype) - P_pi).T[:-1], torch.ones(1, S, dtype=P_pi.dtype)], 0
    )
    rhs = torch.zeros(S, dtype=P_pi.dtype)
    rhs[-1] = 1
    mu = torch.linalg.solve(system, rhs)
    return mu @ (pi * mdp.R).sum(1)
