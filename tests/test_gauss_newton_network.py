"""H2's Gauss-Newton part for a network policy (issue 23): against the weighted Fisher, against
H2 itself where the network is linear, its sign, and H2 = Gauss-Newton part + network term
against torch.func.hessian."""

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torch.func import hessian, jacrev, vmap

from pgn.tasks.gymnasium import network_policy
from pgn.trainer.config import PolicyConfig

f64 = torch.float64


def policy(discrete, hidden, log_std="state_independent", seed=0):
    spaces = type("Spaces", (), {"discrete": discrete, "n_actions": 2, "obs_shape": (3,)})
    return network_policy(spaces, PolicyConfig(hidden=hidden, log_std=log_std), seed)


def batch(pi, seed, n=7):
    g = torch.Generator().manual_seed(seed)
    w = pi.initial() + 0.3 * torch.randn(pi.n_params, generator=g, dtype=f64)
    obs = torch.randn(n, 3, generator=g, dtype=f64)
    actions = pi.sample(w, obs, g)
    weights = torch.rand(n, generator=g, dtype=f64)
    return w, obs, actions, weights


def test_for_a_categorical_head_it_is_minus_the_weighted_fisher():
    pi = policy(True, [6, 4])
    w, obs, actions, c = batch(pi, 1)
    v = torch.randn(pi.n_params, generator=torch.Generator().manual_seed(2), dtype=f64)
    gn = pi.likelihood_gn_product(w, obs, actions, c, v)
    assert torch.allclose(gn, -pi.fisher_vector_product(w, obs, c, v), atol=1e-12, rtol=0)
    full = pi.likelihood_hvp(w, obs, actions, c, v)
    assert not torch.allclose(gn, full, atol=1e-6)  # a hidden layer: the network term is there


@pytest.mark.parametrize("discrete", [True, False])
def test_for_a_policy_linear_in_w_it_is_h2(discrete):
    pi = policy(discrete, [])
    w, obs, actions, c = batch(pi, 3)
    v = torch.randn(pi.n_params, generator=torch.Generator().manual_seed(4), dtype=f64)
    gn = pi.likelihood_gn_product(w, obs, actions, c, v)
    assert torch.allclose(gn, pi.likelihood_hvp(w, obs, actions, c, v), atol=1e-12, rtol=0)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), discrete=st.booleans())
def test_minus_the_gauss_newton_part_is_positive_semidefinite_where_the_head_is_log_concave(
    seed, discrete
):
    """Non-negative weights: a categorical head in any direction, a Gaussian head in directions
    that leave its (state-independent) log-stds alone."""
    pi = policy(discrete, [5], seed=seed % 7)
    w, obs, actions, c = batch(pi, seed)
    v = torch.randn(pi.n_params, generator=torch.Generator().manual_seed(seed + 1), dtype=f64)
    if not discrete:
        v[-pi.n_actions :] = 0.0  # the log-stds, the last n_actions parameters
    assert -(v @ pi.likelihood_gn_product(w, obs, actions, c, v)).item() >= -1e-12


def test_a_gaussian_heads_gauss_newton_part_can_be_indefinite_along_its_log_stds():
    """log N(a; m, s) is not concave in (m, log s): with the log-std free there is a direction
    of positive curvature (found at hypothesis' seed 1064)."""
    pi = policy(False, [5], log_std="learned", seed=1064 % 7)
    w, obs, actions, c = batch(pi, 1064)
    v = torch.randn(pi.n_params, generator=torch.Generator().manual_seed(1065), dtype=f64)
    assert (v @ pi.likelihood_gn_product(w, obs, actions, c, v)).item() > 1.0


@pytest.mark.parametrize("discrete", [True, False])
def test_h2_is_the_gauss_newton_part_plus_the_network_term(discrete):
    """Dense, by torch.func: H2 = sum_n c_n [J_n^T (d2 log pi / dz2) J_n + sum_k (d log pi / dz_k)
    d2 z_k / dw2]; the products agree with the dense Gauss-Newton part."""
    pi = policy(discrete, [4], log_std="learned")
    w, obs, actions, c = batch(pi, 5, n=4)
    H2 = hessian(lambda p: pi.weighted_log_likelihood(p, obs, actions, c))(w)
    z = lambda p: pi._outputs(p, obs)  # noqa: E731
    out, J = z(w), jacrev(z)(w)  # (N, k), (N, k, d)
    head_hessian = vmap(hessian(pi._log_likelihood))(out, actions)  # (N, k, k)
    head_grad = vmap(torch.func.grad(pi._log_likelihood))(out, actions)  # (N, k)
    gn = torch.einsum("n,nkd,nkl,nle->de", c, J, head_hessian, J)
    second = hessian(z)(w)  # (N, k, d, d)
    network = torch.einsum("n,nk,nkde->de", c, head_grad, second)
    assert torch.allclose(H2, gn + network, atol=1e-10, rtol=0)
    eye = torch.eye(pi.n_params, dtype=f64)
    products = torch.stack([pi.likelihood_gn_product(w, obs, actions, c, e) for e in eye], 1)
    assert torch.allclose(products, gn, atol=1e-10, rtol=0)


def test_optimiser_curvature_gauss_newton_trains_and_is_refused_where_it_is_not_given(tmp_path):
    from pgn.trainer.config import ConfigError
    from pgn.trainer.loop import train
    from tests.test_step_batches import STEPS, rows
    from tests.test_train import config

    train(config(*STEPS, "optimiser.curvature=gauss_newton", "iterations=3"), tmp_path / "gn")
    history = rows(tmp_path / "gn")[1:]
    assert [r["direction/negative_curvature"] for r in history] == [0.0] * 3  # q_shift >= 0
    with pytest.raises(ConfigError, match="it reads Statistics.h2_gn, which env=tabular"):
        train(config("optimiser=approximate_newton_cg", "optimiser.curvature=gauss_newton"),
              tmp_path / "tabular")  # fmt: skip
    with pytest.raises(ConfigError, match="optimiser.curvature='exact' is invalid"):
        train(config(*STEPS, "optimiser.curvature=exact"), tmp_path / "bad")
