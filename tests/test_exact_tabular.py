"""The exact oracle against finite differences, torch.func and its own definitions."""

import pytest
import torch
from torch.func import grad

from pgn import exact
from pgn.envs.tabular import gibbs_observer
from pgn.estimators.exact_tabular import solve_chain
from pgn.policies import GibbsPolicy
from pgn.policies.derivatives import hessians

f64 = torch.float64


def objective(mdp, features):
    policy = GibbsPolicy(features.shape[2])
    obs = gibbs_observer(features, mdp.legal)(torch.arange(mdp.n_states))
    return lambda w: solve_chain(mdp.P, mdp.R, mdp.p1, mdp.gamma, policy.probabilities(w, obs))[0]


def central_difference(f, w, eps):
    out = []
    for i in range(w.shape[0]):
        e = torch.zeros_like(w)
        e[i] = eps
        out.append((f(w + e) - f(w - e)) / (2 * eps))
    return torch.stack(out, -1)


def test_gradient_matches_finite_differences_and_autograd(mdp_and_features, params):
    mdp, features = mdp_and_features
    stats = exact.tabular(mdp, features, params)
    U = objective(mdp, features)
    torch.testing.assert_close(stats.gradient, grad(U)(params), rtol=1e-10, atol=1e-12)
    torch.testing.assert_close(
        stats.gradient, central_difference(U, params, 1e-5), rtol=1e-7, atol=1e-9
    )
    assert stats.objective.item() == pytest.approx(U(params).item(), rel=1e-14)


def test_hessian_matches_finite_differences_of_the_gradient(mdp_and_features, params):
    mdp, features = mdp_and_features
    stats = exact.tabular(mdp, features, params)
    fd = central_difference(grad(objective(mdp, features)), params, 1e-5)
    torch.testing.assert_close(stats.hessian, fd, rtol=1e-6, atol=1e-8)
    torch.testing.assert_close(stats.hessian, stats.hessian.T)


def oracle(mdp, features, params):
    """(the exact statistics, the Gibbs policy, its observations, pi (S, A), Q (S, A), d (S,))."""
    policy = GibbsPolicy(features.shape[2])
    obs = gibbs_observer(features, mdp.legal)(torch.arange(mdp.n_states))
    pi = policy.probabilities(params, obs)
    _, _, Q, d = solve_chain(mdp.P, mdp.R, mdp.p1, mdp.gamma, pi)
    return exact.tabular(mdp, features, params), policy, obs, pi, Q, d


def by_pairs(policy, params, obs, weights, outer=False):
    """Over every (s, a) with weights (S, A), by per-pair torch.func derivatives: (sum w hess
    log pi, sum w grad log pi), or with outer=True sum w grad log pi grad^T log pi."""
    S, A = weights.shape
    d = params.shape[0]
    h2, gradient, fisher = torch.zeros(d, d, dtype=f64), torch.zeros(d, dtype=f64), 0
    for a in range(A):
        actions = torch.full((S,), a)
        score = policy.scores(params, obs, actions)
        h2 = h2 + torch.einsum("s,sij->ij", weights[:, a],
                               hessians(policy.log_prob, params, obs, actions))  # fmt: skip
        gradient = gradient + weights[:, a] @ score
        fisher = fisher + torch.einsum("s,si,sj->ij", weights[:, a], score, score)
    return fisher if outer else (h2, gradient)


def test_h2_and_fisher_follow_their_definitions(mdp_and_features, params):
    """h2 = sum d pi Q hess, fisher = sum d pi score score^T, with per-pair torch.func Hessians."""
    mdp, features = mdp_and_features
    stats, policy, obs, pi, Q, d = oracle(mdp, features, params)
    h2, _ = by_pairs(policy, params, obs, d[:, None] * pi * Q)
    fisher = by_pairs(policy, params, obs, d[:, None] * pi, outer=True)
    torch.testing.assert_close(stats.h2, h2, rtol=1e-10, atol=1e-12)
    torch.testing.assert_close(stats.fisher, fisher, rtol=1e-10, atol=1e-12)
    torch.testing.assert_close(stats.d2, torch.diagonal(h2))
    assert d.sum().item() == pytest.approx(1 / (1 - mdp.gamma), rel=1e-12)


def test_h2_is_negative_semidefinite_and_fisher_positive(mdp_and_features):
    mdp, features = mdp_and_features
    for seed in range(10):
        w = 2 * torch.randn(4, generator=torch.Generator().manual_seed(seed), dtype=f64)
        stats = exact.tabular(mdp, features, w)
        assert torch.linalg.eigvalsh(stats.h2).max() <= 1e-12
        assert torch.linalg.eigvalsh(stats.fisher).min() >= -1e-12
        assert (stats.d2 <= 0).all()


def test_em_objective_has_the_gradient_and_h2_at_w_k(mdp_and_features, params):
    mdp, features = mdp_and_features
    stats = exact.tabular(mdp, features, params)
    torch.testing.assert_close(
        stats.likelihood.gradient(params), stats.gradient, rtol=1e-10, atol=1e-12
    )
    torch.testing.assert_close(stats.likelihood.hessian(params), stats.h2, rtol=1e-10, atol=1e-12)


def test_bad_shapes_are_named(mdp_and_features, params):
    mdp, features = mdp_and_features
    with pytest.raises(
        ValueError, match=r"features must have shape \(S, A, d\) with \(S, A\) = \(7, 3\)"
    ):
        exact.tabular(mdp, features[:3], params)
    with pytest.raises(ValueError, match=r"w must have shape \(4,\), got \(5,\)"):
        exact.tabular(mdp, features, torch.zeros(5, dtype=f64))
    with pytest.raises(ValueError, match=r"recurrent state must lie in \[0, 7\), got 9"):
        exact.cycle(mdp, features, params, 9)


def test_a_state_baseline_shifts_h2_by_its_weighted_fisher_and_leaves_the_gradient(
    mdp_and_features, params
):
    """For any b(s): H2[Q - b] = H2[Q] + sum_s d(s) b(s) F_s, and grad U[Q - b] = grad U (issue
    23): with per-pair torch.func Hessians of log pi, against the oracle's H2 and Fisher."""
    mdp, features = mdp_and_features
    stats, policy, obs, pi, Q, d = oracle(mdp, features, params)
    b = torch.linspace(-2.0, 3.0, mdp.n_states, dtype=f64)  # any function of the state
    h2, gradient = by_pairs(policy, params, obs, d[:, None] * pi * (Q - b[:, None]))
    fisher_b = torch.einsum("s,sij->ij", d * b, policy.fisher(params, obs))
    torch.testing.assert_close(h2, stats.h2 + fisher_b, rtol=0, atol=1e-10)
    torch.testing.assert_close(gradient, stats.gradient, rtol=0, atol=1e-10)
    assert (fisher_b.abs() > 1e-3).any()  # the shift is there to see
