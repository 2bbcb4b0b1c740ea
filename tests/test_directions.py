"""Invariances and identities of the search directions (supplement 6.4, 6.8)."""

import math

import pytest
import torch

from pgn import directions, exact
from pgn.core.linalg import safeguarded_divide, safeguarded_solve
from pgn.core.seeds import generator
from pgn.core.statistics import Statistics
from pgn.envs.tabular import TabularMDP
from pgn.estimators import ForwardSampling
from pgn.policies import PerturbationPolicy

f64 = torch.float64


def run(mdp, features, w, direction, steps=3, alpha=0.5):
    """A few fixed-step iterations on exact statistics: the iterates (steps + 1, d)."""
    path = [w]
    for _ in range(steps):
        stats = exact.tabular(mdp, features, w)
        w = w + alpha * direction(stats).vector
        path.append(w)
    return torch.stack(path)


def transformed(features, T):
    """Features phi' = T^T phi, so that w . phi' = (T w) . phi: the reparameterisation v = T w."""
    return features @ T


def test_approximate_newton_is_affine_invariant(mdp_and_features, params):
    mdp, features = mdp_and_features
    T = torch.randn(4, 4, generator=generator(40), dtype=f64) + 2 * torch.eye(4, dtype=f64)
    w0 = torch.linalg.solve(T, params)
    in_v = run(mdp, features, params, directions.approximate_newton)
    in_w = run(mdp, transformed(features, T), w0, directions.approximate_newton)
    torch.testing.assert_close(in_w @ T.T, in_v, rtol=1e-9, atol=1e-10)


def test_steepest_ascent_is_not_affine_invariant(mdp_and_features, params):
    """The same comparison fails for steepest ascent: the invariance test can fail."""
    mdp, features = mdp_and_features
    T = torch.randn(4, 4, generator=generator(40), dtype=f64) + 2 * torch.eye(4, dtype=f64)
    in_v = run(mdp, features, params, directions.steepest)
    in_w = run(mdp, transformed(features, T), torch.linalg.solve(T, params), directions.steepest)
    assert (in_w @ T.T - in_v).abs().max() > 1e-3


def test_diagonal_newton_is_invariant_to_rescaling(mdp_and_features, params):
    mdp, features = mdp_and_features
    T = torch.diag(torch.tensor([0.1, 3.0, 7.0, 0.5], dtype=f64))
    in_v = run(mdp, features, params, directions.diagonal_newton)
    in_w = run(
        mdp, transformed(features, T), params / torch.diagonal(T), directions.diagonal_newton
    )
    torch.testing.assert_close(in_w @ T.T, in_v, rtol=1e-9, atol=1e-10)
    # but not to a general linear map
    T = torch.randn(4, 4, generator=generator(41), dtype=f64) + 2 * torch.eye(4, dtype=f64)
    in_w = run(
        mdp, transformed(features, T), torch.linalg.solve(T, params), directions.diagonal_newton
    )
    assert (in_w @ T.T - in_v).abs().max() > 1e-3


class LinearSystem:
    """s' = A s + b a + noise, reward exp(-|s'|^2): a 2-D test bed with a quadratic log pi."""

    A = torch.tensor([[1.0, 0.1], [0.0, 0.95]], dtype=f64)
    b = torch.tensor([0.0, 0.1], dtype=f64)

    def reset(self, n, g):
        return torch.tensor([1.0, 0.5], dtype=f64) + 0.1 * torch.randn(n, 2, generator=g, dtype=f64)

    def step(self, s, a, g):
        following = (
            s @ self.A.T + a[:, None] * self.b + 0.01 * torch.randn(s.shape, generator=g, dtype=f64)
        )
        return following, torch.exp(-(following**2).sum(1))


def test_em_equals_approximate_newton_with_unit_step_for_a_quadratic_log_policy():
    policy = PerturbationPolicy(2, 0.5)
    sampler = ForwardSampling(LinearSystem(), lambda s: s, policy, 20, 64)
    w = torch.tensor([-1.0, -2.0], dtype=f64)
    stats = sampler(w, generator=generator(42))
    em = directions.em(stats, w)
    newton = directions.approximate_newton(stats, floor=1e-12)
    torch.testing.assert_close(em.vector, newton.vector, rtol=1e-9, atol=1e-12)
    assert em.slope > 0


def test_em_for_gibbs_is_a_converged_m_step(mdp_and_features, params):
    mdp, features = mdp_and_features
    stats = exact.tabular(mdp, features, params)
    step = directions.em(stats, params)
    assert step.diagnostics["em_converged"]
    assert stats.likelihood.gradient(params + step.vector).abs().max() < 1e-8
    # the M-step never decreases U (EM's monotonicity), here by a clear margin
    assert exact.tabular(mdp, features, params + step.vector).objective > stats.objective


def statistics(gradient, curvature):
    return Statistics(
        objective=torch.tensor(0.0, dtype=f64),
        gradient=gradient,
        h2=curvature,
        d2=torch.diagonal(curvature).clone(),
        fisher=-curvature,
        hessian=curvature,
    )


def test_indefinite_curvature_is_safeguarded_and_reported():
    g = torch.tensor([1.0, 1.0, 0.5], dtype=f64)
    indefinite = torch.diag(torch.tensor([-2.0, 1.0, -1e-14], dtype=f64))
    for direction in (directions.approximate_newton, directions.newton, directions.diagonal_newton):
        result = direction(statistics(g, indefinite))
        assert torch.isfinite(result.vector).all() and result.slope > 0
        assert result.diagnostics["safeguarded"]
        assert result.diagnostics["flipped"] == 1 and result.diagnostics["floored"] == 1


def test_well_conditioned_curvature_is_untouched():
    A = torch.tensor([[3.0, 1.0], [1.0, 2.0]], dtype=f64)
    b = torch.tensor([1.0, -1.0], dtype=f64)
    x, report = safeguarded_solve(A, b, 1e-8)
    torch.testing.assert_close(x, torch.linalg.solve(A, b), rtol=1e-12, atol=1e-14)
    assert not report["safeguarded"] and report["condition"] == pytest.approx(
        (5 + 5**0.5) / (5 - 5**0.5)
    )
    x, report = safeguarded_divide(torch.zeros(2, dtype=f64), b, 1e-8)
    assert torch.equal(x, b) and report["degenerate"]


def test_missing_inputs_are_named():
    stats = statistics(torch.ones(2, dtype=f64), -torch.eye(2, dtype=f64))
    with pytest.raises(ValueError, match=r"em needs Statistics\.likelihood"):
        directions.em(stats, torch.zeros(2, dtype=f64))
    no_hessian = Statistics(**{**stats.__dict__, "hessian": None})
    with pytest.raises(ValueError, match=r"newton needs Statistics\.hessian"):
        directions.newton(no_hessian)
    with pytest.raises(ValueError, match="not finite"):
        safeguarded_solve(
            torch.full((2, 2), float("nan"), dtype=f64), torch.ones(2, dtype=f64), 1e-8
        )


def test_natural_gradient_of_gibbs_weights_states_only_by_occupancy(mdp_and_features, params):
    """-H2 = sum_s d(s) V(s) F_s and G = sum_s d(s) F_s (paper-notes 4.6a): with every reward
    equal, V is constant, so the natural and approximate Newton directions are parallel."""
    mdp, features = mdp_and_features
    flat = TabularMDP(mdp.P, torch.ones_like(mdp.R), mdp.p1, mdp.gamma)
    stats = exact.tabular(flat, features, params)
    natural = directions.natural(stats).vector
    newton = directions.approximate_newton(stats).vector
    cosine = natural @ newton / (natural.norm() * newton.norm())
    assert cosine.item() == pytest.approx(1.0, abs=1e-10)


# parameters of the conftest MDP at which G, -H2, -D2, -H, -(H1' + H2) and its diagonal are all
# positive definite and the seven directions are pairwise more than 10 degrees apart (searched)
DISTINCT = torch.tensor(
    [-0.8371772007234641, 3.9409945860314473, -1.83403080324798, -0.9786439599003487], dtype=f64
)
CLOSED_FORMS = {
    "steepest": lambda s: s.gradient,
    "natural": lambda s: torch.linalg.solve(s.fisher, s.gradient),
    "approximate_newton": lambda s: torch.linalg.solve(-s.h2, s.gradient),
    "diagonal_newton": lambda s: s.gradient / -s.d2,
    "newton": lambda s: torch.linalg.solve(-s.hessian, s.gradient),
    "gauss_newton": lambda s: torch.linalg.solve(-(s.h1 + s.h2), s.gradient),
    "diagonal_gauss_newton": lambda s: s.gradient / -(torch.diagonal(s.h1) + s.d2),
}


@pytest.mark.parametrize("name", sorted(CLOSED_FORMS))
def test_each_direction_is_its_own_formula_where_the_formulas_differ(mdp_and_features, name):
    """Each direction equals its own closed form, and is more than 5 degrees from every other
    one, so a direction preconditioned by another's curvature (the Fisher for -H2, -H2 for -H)
    fails here."""
    mdp, features = mdp_and_features
    stats = exact.tabular(mdp, features, DISTINCT)
    ours = getattr(directions, name)(stats).vector
    torch.testing.assert_close(ours, CLOSED_FORMS[name](stats), rtol=1e-9, atol=1e-12)
    for other, formula in CLOSED_FORMS.items():
        if other != name:
            cosine = torch.nn.functional.cosine_similarity(ours, formula(stats), dim=0)
            assert cosine < math.cos(math.radians(5)), other


def test_agreement_measures_angles_and_how_far_h2_is_from_a_multiple_of_the_fisher():
    from pgn.directions.agreement import agreement

    G = torch.diag(torch.tensor([1.0, 4.0], dtype=f64))
    g = torch.tensor([1.0, 1.0], dtype=f64)

    def stats(h2):
        return Statistics(torch.tensor(0.0, dtype=f64), g, h2, torch.diagonal(h2).clone(), G)

    same = agreement(stats(-3 * G))  # -H2 = 3 G: approximate Newton is natural gradient
    assert same["h2_fisher_scale"] == pytest.approx(3) and same["h2_fisher_residual"] < 1e-12
    assert same["angle/natural-approximate_newton"] < 1e-6
    # steepest (1, 1) against natural (1, 1/4): 45 - atan(1/4) degrees apart
    assert same["angle/steepest-natural"] == pytest.approx(45 - math.degrees(math.atan(0.25)))
    apart = agreement(stats(-torch.eye(2, dtype=f64)))  # -H2 = I: not a multiple of G
    assert apart["h2_fisher_residual"] > 0.3
    assert apart["angle/steepest-approximate_newton"] < 1e-6


@pytest.mark.parametrize("name", sorted(CLOSED_FORMS))
def test_each_direction_declares_exactly_what_it_reads(mdp_and_features, name):
    """With only its declared `needs` (pgn.core.statistics.needs) the direction gives the same
    vector as with every statistic; without any one of them it names the missing field. So an
    estimator that computes only the declared needs (the arm's) cannot change a direction."""
    import dataclasses

    mdp, features = mdp_and_features
    full = exact.tabular(mdp, features, DISTINCT)
    direction = getattr(directions, name)
    kept = {f: getattr(full, f) for f in direction.needs}
    bare = Statistics(objective=full.objective, gradient=full.gradient, **kept)
    torch.testing.assert_close(direction(bare).vector, direction(full).vector, rtol=0, atol=0)
    for field in direction.needs:
        with pytest.raises(ValueError, match=rf"{name} needs Statistics\.{field}"):
            direction(dataclasses.replace(bare, **{field: None}))


@pytest.mark.parametrize("name", sorted(set(CLOSED_FORMS) - {"steepest"}))
def test_each_direction_inverts_a_positive_curvature_not_its_negative(mdp_and_features, name):
    """At DISTINCT every preconditioner (G, -H2, -D2, -H, -(H1' + H2)) is positive definite, so
    the safeguard flips nothing and its smallest eigenvalue is > 0. The safeguard divides by |eig|,
    so inverting H2 instead of -H2 gives the same vector: only these diagnostics see the sign."""
    mdp, features = mdp_and_features
    diagnostics = getattr(directions, name)(exact.tabular(mdp, features, DISTINCT)).diagnostics
    assert diagnostics["flipped"] == 0 and diagnostics["eig_min"] > 0
