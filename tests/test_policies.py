"""Closed forms against torch.func, Fisher definitions, samplers and M-steps of the policies."""

import pytest
import torch
from torch.func import grad

from pgn.core.seeds import generator
from pgn.policies import GibbsPolicy, LinearGaussianPolicy, PerturbationPolicy, derivatives

f64 = torch.float64


def gibbs_batch(n=40, A=6, d=5, seed=0):
    g = generator(seed)
    phi = torch.randn(n, A, d, generator=g, dtype=f64)
    legal = torch.rand(n, A, generator=g) < 0.7
    legal[:, 0] = True
    return GibbsPolicy(d), torch.randn(d, generator=g, dtype=f64), (phi, legal)


def gaussian_batch(n=40, seed=0):
    g = generator(seed)
    policy = LinearGaussianPolicy(6, 3)
    params = torch.randn(policy.n_params, generator=g, dtype=f64) * 0.5
    obs = torch.randn(n, 6, generator=g, dtype=f64)
    return policy, params, obs, policy.sample(params, obs, g)


def perturbation_batch(n=40, seed=0):
    g = generator(seed)
    policy = PerturbationPolicy(2, 0.7)
    params = torch.tensor([3.0, -2.0], dtype=f64)
    obs = torch.randn(n, 2, generator=g, dtype=f64)
    return policy, params, obs, policy.sample(params, obs, g)


def all_batches():
    policy, params, obs = gibbs_batch()
    actions = policy.sample(params, obs, generator(1))
    return [(policy, params, obs, actions), gaussian_batch(), perturbation_batch()]


@pytest.mark.parametrize("case", all_batches(), ids=["gibbs", "gaussian", "perturbation"])
def test_closed_form_scores_and_hessians_equal_torch_func(case):
    policy, params, obs, actions = case
    func_scores = derivatives.scores(policy.log_prob, params, obs, actions)
    torch.testing.assert_close(
        policy.scores(params, obs, actions), func_scores, rtol=1e-10, atol=1e-12
    )
    reverse = derivatives.hessians(policy.log_prob, params, obs, actions)
    forward = derivatives.hessians_forward_over_reverse(policy.log_prob, params, obs, actions)
    torch.testing.assert_close(reverse, forward, rtol=1e-10, atol=1e-12)
    torch.testing.assert_close(
        policy.hessians(params, obs, actions), reverse, rtol=1e-10, atol=1e-12
    )
    assert torch.isfinite(reverse).all()


@pytest.mark.parametrize("case", all_batches(), ids=["gibbs", "gaussian", "perturbation"])
def test_hessian_vector_product_matches_hessian(case):
    policy, params, obs, actions = case
    weights = torch.rand(actions.shape[0], generator=generator(3), dtype=f64)
    total = derivatives.weighted_sum(policy.log_prob, obs, actions, weights)
    full = torch.func.hessian(total)(params)
    v = torch.randn(params.shape[0], generator=generator(4), dtype=f64)
    torch.testing.assert_close(derivatives.hvp(total, params, v), full @ v, rtol=1e-10, atol=1e-12)
    per_sample = torch.einsum("n,nij->ij", weights, policy.hessians(params, obs, actions))
    torch.testing.assert_close(full, per_sample, rtol=1e-10, atol=1e-12)


def test_gibbs_scores_match_finite_differences():
    policy, params, obs = gibbs_batch(n=5)
    actions = policy.sample(params, obs, generator(2))
    eps = 1e-6
    for i in range(params.shape[0]):
        e = torch.zeros_like(params)
        e[i] = eps
        plus = torch.stack(
            [policy.log_prob(params + e, (p, m), a) for p, m, a in zip(*obs, actions, strict=True)]
        )
        minus = torch.stack(
            [policy.log_prob(params - e, (p, m), a) for p, m, a in zip(*obs, actions, strict=True)]
        )
        fd = (plus - minus) / (2 * eps)
        torch.testing.assert_close(
            policy.scores(params, obs, actions)[:, i], fd, rtol=1e-6, atol=1e-8
        )


def test_gibbs_fisher_is_the_expected_score_outer_product():
    policy, params, obs = gibbs_batch(n=8)
    p = policy.probabilities(params, obs)
    A = p.shape[1]
    expected = torch.zeros(8, params.shape[0], params.shape[0], dtype=f64)
    for a in range(A):
        actions = torch.full((8,), a)
        s = policy.scores(params, obs, actions)
        expected += p[:, a, None, None] * s[:, :, None] * s[:, None, :]
    torch.testing.assert_close(policy.fisher(params, obs), expected, rtol=1e-10, atol=1e-12)


def test_gibbs_masks_illegal_actions_and_normalises():
    policy, params, obs = gibbs_batch()
    p = policy.probabilities(params, obs)
    assert (p[~obs[1]] == 0).all()
    torch.testing.assert_close(p.sum(1), torch.ones(p.shape[0], dtype=f64))
    actions = policy.sample(params, obs, generator(5))
    assert obs[1][torch.arange(actions.shape[0]), actions].all()


def test_gibbs_sampler_frequencies_match_probabilities():
    policy, params, (phi, legal) = gibbs_batch(n=1)
    n = 200_000
    obs = (phi.expand(n, -1, -1), legal.expand(n, -1))
    counts = torch.bincount(policy.sample(params, obs, generator(6)), minlength=phi.shape[1])
    p = policy.probabilities(params, (phi, legal))[0]
    stderr = torch.sqrt(p * (1 - p) / n)
    assert ((counts / n - p).abs() <= 4 * stderr + 1e-12).all()


@pytest.mark.parametrize(
    "make", [gaussian_batch, perturbation_batch], ids=["gaussian", "perturbation"]
)
def test_gaussian_fisher_matches_monte_carlo(make):
    """E_a[score score^T] at one state, from 200k actions, within 4 standard errors."""
    policy, params, obs, _ = make(n=1)
    n = 200_000
    states = obs.expand(n, -1)
    actions = policy.sample(params, states, generator(7))
    s = policy.scores(params, states, actions)
    outer = s[:, :, None] * s[:, None, :]
    mean, stderr = outer.mean(0), outer.std(0) / n**0.5
    assert ((mean - policy.fisher(params, obs)[0]).abs() <= 4 * stderr + 1e-9).all()


@pytest.mark.parametrize(
    "make", [gaussian_batch, perturbation_batch], ids=["gaussian", "perturbation"]
)
def test_m_step_maximises_the_weighted_likelihood(make):
    policy, params, obs, actions = make(n=200)
    weights = torch.rand(200, generator=generator(8), dtype=f64)
    best = policy.m_step(obs, actions, weights)
    total = derivatives.weighted_sum(policy.log_prob, obs, actions, weights)
    assert grad(total)(best).abs().max() < 1e-8
    for scale in (1e-3, 1e-2):
        nudge = scale * torch.randn(best.shape[0], generator=generator(9), dtype=f64)
        assert total(best + nudge) < total(best)


def test_gaussian_flat_layout_is_row_major():
    policy = LinearGaussianPolicy(2, 3)
    params = torch.arange(policy.n_params, dtype=f64)
    gain, offset, rho = policy.unflatten(params)
    assert policy.n_params == 10
    assert gain[1, 0].item() == 2 and offset.tolist() == [6, 7, 8] and rho.item() == 9
    assert LinearGaussianPolicy(6, 3).n_params == 22


def test_bad_parameter_shape_is_named():
    policy = GibbsPolicy(4)
    with pytest.raises(ValueError, match=r"GibbsPolicy expects params of shape \(4,\), got"):
        policy.check_params(torch.zeros(3, dtype=f64))
    with pytest.raises(ValueError, match="sigma_eps > 0, got -1"):
        PerturbationPolicy(2, -1)


def test_gaussian_curvatures_from_moments_equal_the_per_sample_sums():
    """LinearGaussianPolicy.expected_hessian / expected_fisher (the arm's fast path: H2 and the
    Fisher from a mixture's first two moments) against the per-sample closed forms summed with
    the weights, on a random weighted sample and batched over two parameter vectors."""
    policy, g = LinearGaussianPolicy(6, 3), torch.Generator().manual_seed(4)
    params = torch.randn(2, 22, generator=g, dtype=torch.float64)
    z = torch.randn(18, 9, generator=g, dtype=torch.float64)
    weights = torch.rand(18, generator=g, dtype=torch.float64)
    obs, actions = z[:, :6], z[:, 6:]
    moments = lambda x: (  # noqa: E731
        torch.stack([weights.sum()] * 2),
        torch.stack([(weights[:, None] * x).sum(0)] * 2),
        torch.stack([torch.einsum("n,ni,nj->ij", weights, x, x)] * 2),
    )
    h2 = policy.expected_hessian(params, *moments(z))
    fisher = policy.expected_fisher(params, *moments(obs))
    for i in range(2):
        per_sample = torch.einsum("n,nij->ij", weights, policy.hessians(params[i], obs, actions))
        torch.testing.assert_close(h2[i], per_sample, rtol=1e-12, atol=1e-12)
        per_sample = torch.einsum("n,nij->ij", weights, policy.fisher(params[i], obs))
        torch.testing.assert_close(fisher[i], per_sample, rtol=1e-12, atol=1e-12)
