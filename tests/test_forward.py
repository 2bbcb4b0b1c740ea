"""Forward-sampling estimates against the exact oracle, within 4 standard errors."""

import pytest
import torch

from pgn import exact
from pgn.core.seeds import generator
from pgn.envs.tabular import gibbs_observer
from pgn.estimators import ForwardSampling
from pgn.policies import GibbsPolicy

FIELDS = ("objective", "gradient", "h2", "d2", "fisher", "hessian", "h1")


def sampler(mdp, features, n):
    # gamma^H = 0.8^120 ~ 2e-12: the truncation is far below the standard errors
    return ForwardSampling(
        mdp, gibbs_observer(features, mdp.legal), GibbsPolicy(4), 120, n, mdp.gamma
    )


def test_estimates_agree_with_exact_values(mdp_and_features, params):
    mdp, features = mdp_and_features
    truth = exact.tabular(mdp, features, params)
    estimate = sampler(mdp, features, 4000)(params, generator=generator(21))
    for name in FIELDS:
        z = (getattr(estimate, name) - getattr(truth, name)) / getattr(estimate.stderr, name)
        assert z.abs().max() < 4, f"{name}: max |z| = {z.abs().max():.2f}"
    assert estimate.samples == 4000 * 120


def test_a_wrong_target_is_detected(mdp_and_features, params):
    """The 4-standard-error check has power: the gradient at other parameters fails it."""
    mdp, features = mdp_and_features
    other = exact.tabular(mdp, features, params + 0.5)
    estimate = sampler(mdp, features, 4000)(params, generator=generator(21))
    z = (estimate.gradient - other.gradient) / estimate.stderr.gradient
    assert z.abs().max() > 4


def test_em_objective_reuses_the_same_samples(mdp_and_features, params):
    mdp, features = mdp_and_features
    estimate = sampler(mdp, features, 200)(params, generator=generator(22))
    torch.testing.assert_close(
        estimate.likelihood.gradient(params), estimate.gradient, rtol=1e-10, atol=1e-12
    )
    torch.testing.assert_close(
        estimate.likelihood.hessian(params), estimate.h2, rtol=1e-10, atol=1e-12
    )


def test_same_generator_seed_gives_identical_estimates(mdp_and_features, params):
    mdp, features = mdp_and_features
    a = sampler(mdp, features, 50)(params, generator=generator(5))
    b = sampler(mdp, features, 50)(params, generator=generator(5))
    assert torch.equal(a.h2, b.h2) and torch.equal(a.gradient, b.gradient)


def test_bad_arguments_are_named(mdp_and_features):
    mdp, features = mdp_and_features
    with pytest.raises(ValueError, match="n_trajectories must be >= 2, got 1"):
        sampler(mdp, features, 1)
    with pytest.raises(ValueError, match=r"gamma must lie in \(0, 1\], got 1.5"):
        ForwardSampling(mdp, None, GibbsPolicy(4), 10, 10, 1.5)
