"""TorchPolicy: any nn.Module on a flat parameter vector, against the dense torch.func
derivatives on a small network (issue 10)."""

import pytest
import torch
from torch.func import hessian

from pgn.policies.derivatives import weighted_sum
from pgn.policies.torch_policy import TorchPolicy

f64 = torch.float64


def mlp(n_in, n_out, seed=0):
    torch.manual_seed(seed)
    return torch.nn.Sequential(
        torch.nn.Linear(n_in, 5), torch.nn.Tanh(), torch.nn.Linear(5, n_out)
    ).to(f64)


def batch(policy, n=30, n_in=3, seed=1):
    g = torch.Generator().manual_seed(seed)
    w = policy.initial() + 0.3 * torch.randn(policy.n_params, generator=g, dtype=f64)
    obs = torch.randn(n, n_in, generator=g, dtype=f64)
    actions = policy.sample(w, obs, g)
    weights = torch.rand(n, generator=g, dtype=f64)
    return w, obs, actions, weights


POLICIES = {
    "categorical": lambda: TorchPolicy(mlp(3, 4), "categorical", 4),
    "gaussian": lambda: TorchPolicy(mlp(3, 2), "gaussian", 2),
    "gaussian-learned": lambda: TorchPolicy(mlp(3, 4), "gaussian", 2, log_std="learned"),
}


@pytest.mark.parametrize("name", sorted(POLICIES))
def test_log_prob_is_the_modules_distribution(name):
    policy = POLICIES[name]()
    w, obs, actions, _ = batch(policy)
    out = policy.module(obs[:1])[0]  # the module's own parameters: w minus the random shift
    w0 = policy.initial()
    if policy.head == "categorical":
        expected = torch.log_softmax(out, -1)[actions[0]]
    else:
        mean = out[:2]
        log_std = out[2:] if policy.log_std == "learned" else torch.zeros(2, dtype=f64)
        expected = torch.distributions.Normal(mean, log_std.exp()).log_prob(actions[0]).sum()
    torch.testing.assert_close(policy.log_prob(w0, obs[0], actions[0]), expected)


@pytest.mark.parametrize("name", sorted(POLICIES))
def test_products_equal_the_dense_matrices(name):
    """H2 v by jvp(grad) against torch.func.hessian of the weighted log-likelihood, and the
    Fisher-vector product against the dense per-state Fishers, to 1e-10."""
    policy = POLICIES[name]()
    w, obs, actions, weights = batch(policy)
    v = torch.randn(policy.n_params, generator=torch.Generator().manual_seed(2), dtype=f64)
    dense = hessian(weighted_sum(policy.log_prob, obs, actions, weights))(w)
    torch.testing.assert_close(
        policy.likelihood_hvp(w, obs, actions, weights, v), dense @ v, rtol=1e-10, atol=1e-10
    )
    fisher = torch.einsum("n,nij->ij", weights, policy.fisher(w, obs))
    torch.testing.assert_close(
        policy.fisher_vector_product(w, obs, weights, v), fisher @ v, rtol=1e-10, atol=1e-10
    )


@pytest.mark.parametrize("name", sorted(POLICIES))
def test_the_fisher_is_the_expected_negative_hessian_over_actions(name):
    """G(s) = E_{a ~ pi(.|s)}[-grad grad^T log pi]: exactly over the categorical's actions, and for
    the Gaussian over its 2 n_a sigma points (exact, as the Hessian is quadratic in a). The
    network's own curvature (the second derivatives of logits or means) enters each -Hessian but
    averages to zero over the actions, so a Fisher that kept it (a Gauss-Newton slip) fails."""
    policy = POLICIES[name]()
    w, obs, _, _ = batch(policy, n=4)
    for s in obs:
        if policy.head == "categorical":
            p = torch.softmax(policy._outputs(w, s[None])[0], -1)
            actions = torch.arange(4)
            weights = p
        else:
            out = policy._outputs(w, s[None])[0]
            mean, std = out[:2], out[2:].exp()
            steps = torch.cat([torch.eye(2), -torch.eye(2)]).to(f64) * 2**0.5
            actions = mean + steps * std
            weights = torch.full((4,), 0.25, dtype=f64)
        states = s.expand(len(actions), *s.shape)
        expected = -torch.einsum("n,nij->ij", weights, policy.hessians(w, states, actions))
        torch.testing.assert_close(policy.fisher(w, s[None])[0], expected, rtol=1e-9, atol=1e-10)


def test_scores_are_per_sample_gradients():
    policy = POLICIES["gaussian"]()
    w, obs, actions, _ = batch(policy, n=5)
    for n in range(5):
        leaf = w.clone().requires_grad_(True)
        (expected,) = torch.autograd.grad(policy.log_prob(leaf, obs[n], actions[n]), leaf)
        torch.testing.assert_close(policy.scores(w, obs, actions)[n], expected)


def test_bad_heads_and_module_outputs_are_named():
    with pytest.raises(ValueError, match="head must be one of"):
        TorchPolicy(mlp(3, 2), "beta", 2)
    policy = TorchPolicy(mlp(3, 3), "gaussian", 2)
    with pytest.raises(ValueError, match=r"outputs 3 values per observation.*needs 2"):
        policy.log_prob(policy.initial(), torch.zeros(3, dtype=f64), torch.zeros(2, dtype=f64))
