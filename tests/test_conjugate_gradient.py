"""Hessian-free directions (issue 10): conjugate gradients on curvature products against the
dense solves, the negative-curvature safeguard, and the products of a TorchPolicy."""

import dataclasses

import pytest
import torch

from pgn import directions, exact
from pgn.core.linalg import NonFiniteCurvature, conjugate_gradient
from pgn.core.statistics import Statistics
from pgn.policies.derivatives import weighted_sum
from tests.test_directions import DISTINCT

f64 = torch.float64


def spd(d, seed=0):
    """A random symmetric positive definite (d, d) matrix with condition number 1e3."""
    g = torch.Generator().manual_seed(seed)
    q, _ = torch.linalg.qr(torch.randn(d, d, generator=g, dtype=f64))
    return q @ torch.diag(torch.logspace(0, 3, d, dtype=f64)) @ q.T


def test_cg_equals_the_dense_solve_on_a_positive_definite_matrix():
    A = spd(30)
    b = torch.randn(30, generator=torch.Generator().manual_seed(1), dtype=f64)
    x, report = conjugate_gradient(lambda v: A @ v, b, tolerance=1e-12, max_iterations=200)
    exact_x = torch.linalg.solve(A, b)
    assert (x - exact_x).norm() / exact_x.norm() < 1e-8
    assert not report["negative_curvature"] and report["cg_residual"] <= 1e-12


def test_cg_stops_at_negative_curvature_with_an_ascent_direction_and_says_so():
    """An indefinite A (a neural policy's -H2): the result is finite, b^T x > 0, and the report
    names the safeguard; with A negative definite from the start it returns b itself."""
    A = spd(12)
    A[0, 0] = -50.0
    b = torch.ones(12, dtype=f64)
    for matrix in (A, -spd(12)):
        x, report = conjugate_gradient(lambda v, m=matrix: m @ v, b)
        assert torch.isfinite(x).all() and (b @ x).item() > 0
        assert report["negative_curvature"] and report["safeguarded"]
    assert torch.equal(conjugate_gradient(lambda v: -v, b)[0], b)


def test_cg_refuses_non_finite_products_and_returns_zero_for_a_zero_gradient():
    with pytest.raises(NonFiniteCurvature, match="not finite"):
        conjugate_gradient(lambda v: v * float("nan"), torch.ones(3, dtype=f64))
    x, report = conjugate_gradient(lambda v: v, torch.zeros(3, dtype=f64))
    assert torch.equal(x, torch.zeros(3, dtype=f64)) and report["cg_iterations"] == 0


@pytest.mark.parametrize(
    "cg, dense", [("approximate_newton_cg", "approximate_newton"), ("natural_cg", "natural")]
)
def test_cg_directions_reach_the_dense_directions(mdp_and_features, cg, dense):
    """On exact tabular statistics where -H2 and G are positive definite (DISTINCT), the CG
    directions equal the dense ones to 1e-8, from the matrices and from products alone."""
    mdp, features = mdp_and_features
    stats = exact.tabular(mdp, features, DISTINCT)
    expected = getattr(directions, dense)(stats).vector
    ours = getattr(directions, cg)(stats).vector
    assert (ours - expected).norm() / expected.norm() < 1e-8
    name = "h2" if cg == "approximate_newton_cg" else "fisher"
    matrix = getattr(stats, name)
    products = dataclasses.replace(stats, **{name: None, f"{name}_product": lambda v: matrix @ v})
    assert (getattr(directions, cg)(products).vector - expected).norm() / expected.norm() < 1e-8
    bare = Statistics(objective=stats.objective, gradient=stats.gradient)
    with pytest.raises(ValueError, match=rf"{cg} needs Statistics\.{name} or"):
        getattr(directions, cg)(bare)


def _torch_statistics(policy, n, seed=1):
    from tests.test_torch_policy import batch

    w, obs, actions, weights = batch(policy, n=n, seed=seed)
    likelihood = weighted_sum(policy.log_prob, obs, actions, weights)
    stats = Statistics(
        objective=torch.tensor(0.0, dtype=f64),
        gradient=torch.func.grad(likelihood)(w),
        h2_product=lambda v: policy.likelihood_hvp(w, obs, actions, weights, v),
    )
    return stats, torch.func.hessian(likelihood)(w)


def test_cg_on_a_torch_policy_matches_the_dense_h2_without_forming_it():
    """A linear softmax policy (log pi concave in w, so -H2 >= 0, singular along the logits'
    common shift): CG on TorchPolicy's H2-vector products reaches pinv(-H2) grad U to 1e-8."""
    from pgn.policies.torch_policy import TorchPolicy

    torch.manual_seed(0)
    policy = TorchPolicy(torch.nn.Linear(3, 4).to(f64), "categorical", 4)
    stats, h2 = _torch_statistics(policy, 80)
    direction = directions.approximate_newton_cg(stats, 1e-13, 10 * policy.n_params)
    expected = torch.linalg.pinv(-h2, hermitian=True) @ stats.gradient
    assert (direction.vector - expected).norm() / expected.norm() < 1e-8
    assert not direction.diagnostics["negative_curvature"]


def test_cg_on_a_neural_policy_with_indefinite_h2_stays_an_ascent_direction():
    """A tanh MLP's H2 is indefinite (-H2's smallest eigenvalue about -6 here): CG stops at the
    negative curvature, says so, and returns a finite ascent direction."""
    from tests.test_torch_policy import POLICIES

    stats, h2 = _torch_statistics(POLICIES["gaussian"](), 60)
    assert torch.linalg.eigvalsh(-h2).min() < 0
    direction = directions.approximate_newton_cg(stats, 1e-12, 200)
    assert torch.isfinite(direction.vector).all() and direction.slope > 0
    assert direction.diagnostics["negative_curvature"] and direction.diagnostics["safeguarded"]


def test_damped_cg_solves_the_damped_system_whatever_the_scale_of_a():
    """damping=0.3: x = (A + lambda I)^-1 b with lambda = 0.3 b^T A b / b^T b, to 1e-8; and A
    scaled by 1e4 gives x / 1e4 (the damping is relative)."""
    A = spd(20, seed=2)
    b = torch.randn(20, generator=torch.Generator().manual_seed(3), dtype=f64)
    lam = 0.3 * (b @ A @ b).item() / (b @ b).item()
    x, report = conjugate_gradient(lambda v: A @ v, b, tolerance=1e-13, damping=0.3)
    exact_x = torch.linalg.solve(A + lam * torch.eye(20, dtype=f64), b)
    assert (x - exact_x).norm() / exact_x.norm() < 1e-8
    assert report["damping_lambda"] == pytest.approx(lam, rel=1e-12)
    scaled, _ = conjugate_gradient(lambda v: 1e4 * (A @ v), b, tolerance=1e-13, damping=0.3)
    torch.testing.assert_close(scaled * 1e4, x, rtol=1e-8, atol=0)


def test_absolute_damping_tolerance_and_a_start_are_trpos():
    """damping_scale=absolute: x = (A + 0.3 I)^-1 b, so A scaled by 1e4 no longer gives x / 1e4;
    tolerance_scale=absolute stops once |r|^2 < tolerance, where the relative rule goes on; a
    start x_0 is the first iterate (the solution itself needs no product more)."""
    A = spd(20, seed=2)
    b = torch.randn(20, generator=torch.Generator().manual_seed(3), dtype=f64)
    trpo = {"damping": 0.3, "damping_scale": "absolute", "tolerance_scale": "absolute",
            "max_iterations": 200}  # fmt: skip
    x, report = conjugate_gradient(lambda v: A @ v, b, tolerance=1e-26, **trpo)
    exact_x = torch.linalg.solve(A + 0.3 * torch.eye(20, dtype=f64), b)
    assert (x - exact_x).norm() / exact_x.norm() < 1e-8 and report["damping_lambda"] == 0.3
    scaled, _ = conjugate_gradient(lambda v: 1e4 * (A @ v), b, tolerance=1e-26, **trpo)
    assert (scaled * 1e4 - x).norm() / x.norm() > 0.1
    tiny = 1e-6 * b / b.norm()  # |b|^2 = 1e-12 < 1e-10
    x, report = conjugate_gradient(lambda v: A @ v, tiny, tolerance_scale="absolute")
    assert report["cg_iterations"] == 0 and not x.any()
    assert conjugate_gradient(lambda v: A @ v, tiny)[1]["cg_iterations"] > 0
    x, report = conjugate_gradient(lambda v: A @ v, b, start=exact_x, **trpo)
    assert report["cg_iterations"] == 0 and torch.equal(x, exact_x)
    with pytest.raises(ValueError, match="a start needs damping_scale='absolute'"):
        conjugate_gradient(lambda v: A @ v, b, start=exact_x)
