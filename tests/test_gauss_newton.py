"""The first Gauss-Newton method (H1' + H2): the Hessian decomposition H = H1' + H2 + H12 + H12^T as
an exact identity on tabular MDPs, what H12 + H12^T measures at interior optima, and the two
directions against their own closed forms."""

import numpy as np
import pytest
import torch
from scipy.optimize import minimize

from pgn import exact
from pgn.core.seeds import generator
from pgn.core.statistics import Statistics
from pgn.directions import (
    approximate_newton,
    diagonal_gauss_newton,
    gauss_newton,
    natural,
    newton,
)
from pgn.envs.tabular import random_mdp
from pgn.estimators.exact_tabular import cross_terms


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_hessian_is_h1_prime_plus_h2_plus_the_cross_terms(seed):
    """Against torch.func.hessian of the exact U, to 1e-9; the Fisher in H1''s place fails."""
    mdp, features = random_mdp(9, 3, 5, 0.85, generator(seed), branching=3, reward_density=0.5)
    w = torch.randn(5, generator=generator(100 + seed), dtype=torch.float64)
    stats = exact.tabular(mdp, features, w)
    cross = cross_terms(mdp, features, w)
    assert (stats.hessian - (stats.h1 + stats.h2 + cross + cross.T)).abs().max() < 1e-9
    wrong = stats.fisher + stats.h2 + cross + cross.T
    assert (stats.hessian - wrong).abs().max() > 1e-3


def _interior_optimum(seed: int, d: int):
    mdp, features = random_mdp(12, 4, d, 0.9, generator(seed), branching=3, reward_density=0.4)

    def loss(x):
        stats = exact.tabular(mdp, features, torch.tensor(x))
        return -stats.objective.item(), -stats.gradient.numpy()

    found = minimize(loss, np.zeros(d), jac=True, method="BFGS", options={"gtol": 1e-11})
    return mdp, features, torch.tensor(found.x)


def test_the_cross_terms_do_not_vanish_at_interior_optima_of_aliased_gibbs_policies():
    """At a maximiser of U inside parameter space (few shared features, so the best policy of the
    class is stochastic) the decomposition still holds, but ||H12 + H12^T|| / ||H|| is 0.01 to
    0.74 on these instances: the dropped terms are not negligible there (README)."""
    ratios = []
    for seed, d in ((1, 2), (6, 2), (10, 3), (11, 2), (15, 2)):
        mdp, features, w = _interior_optimum(seed, d)
        stats = exact.tabular(mdp, features, w)
        assert stats.gradient.abs().max() < 1e-9 and w.norm() < 30
        assert torch.linalg.eigvalsh(stats.hessian).max() < 0  # a maximum
        cross = cross_terms(mdp, features, w)
        assert (stats.hessian - (stats.h1 + stats.h2 + cross + cross.T)).abs().max() < 1e-9
        ratios.append(
            (torch.linalg.norm(cross + cross.T) / torch.linalg.norm(stats.hessian)).item()
        )
    assert min(ratios) < 0.05 and max(ratios) > 0.5, ratios


# a policy of the conftest MDP at which -(H1' + H2) is positive definite (found by a search over
# random parameters; at most parameters there H1' outweighs -H2 in some direction)
DEFINITE = torch.tensor(
    [-1.1657653869303355, 1.5358830133968977, 0.11418531555559071, -2.3787491681628072],
    dtype=torch.float64,
)


def _stats(mdp_and_features, w):
    mdp, features = mdp_and_features
    return exact.tabular(mdp, features, w)


def test_gauss_newton_is_its_own_closed_form_and_differs_from_the_others(mdp_and_features):
    """Where -(H1' + H2) is positive definite the direction is its solve, and it differs from
    approximate Newton, natural gradient and Newton by more than 5 degrees."""
    stats = _stats(mdp_and_features, DEFINITE)
    curvature = -(stats.h1 + stats.h2)
    assert torch.linalg.eigvalsh(curvature).min() > 0
    direction = gauss_newton(stats)
    torch.testing.assert_close(direction.vector, torch.linalg.solve(curvature, stats.gradient))
    assert not direction.diagnostics["safeguarded"]
    for other in (approximate_newton(stats), natural(stats), newton(stats)):
        cosine = torch.nn.functional.cosine_similarity(direction.vector, other.vector, dim=0)
        assert cosine < np.cos(np.radians(5)), other.name


def test_an_indefinite_gauss_newton_matrix_is_safeguarded_into_an_ascent_direction(
    mdp_and_features, params
):
    stats = _stats(mdp_and_features, params)
    assert torch.linalg.eigvalsh(-(stats.h1 + stats.h2)).min() < 0  # H1' outweighs -H2 here
    for direction in (gauss_newton(stats), diagonal_gauss_newton(stats)):
        assert direction.slope > 0 and direction.diagnostics["safeguarded"], direction.name


def test_diagonal_gauss_newton_is_its_own_closed_form(mdp_and_features):
    stats = _stats(mdp_and_features, DEFINITE)
    curvature = -(torch.diagonal(stats.h1) + stats.d2)
    assert (curvature > 0).all()
    torch.testing.assert_close(
        diagonal_gauss_newton(stats).vector, stats.gradient / curvature, rtol=1e-12, atol=0
    )


def test_without_h1_the_directions_say_so():
    stats = Statistics(
        objective=torch.tensor(1.0, dtype=torch.float64),
        gradient=torch.ones(2, dtype=torch.float64),
        h2=-torch.eye(2, dtype=torch.float64),
        d2=-torch.ones(2, dtype=torch.float64),
        fisher=torch.eye(2, dtype=torch.float64),
    )
    for direction in (gauss_newton, diagonal_gauss_newton):
        with pytest.raises(ValueError, match=r"needs Statistics\.h1"):
            direction(stats)
