"""Algorithm 1 against the exact per-cycle statistics of a tabular MDP (supplement 6.5)."""

import torch
from torch.func import grad

from pgn import exact
from pgn.core.seeds import generator
from pgn.envs.tabular import gibbs_observer
from pgn.estimators import RecurrentState
from pgn.policies import GibbsPolicy
from tests.conftest import single_action_recurrent_mdp


def estimator(mdp, features, n_cycles, baseline=False):
    return RecurrentState(
        mdp,
        gibbs_observer(features, mdp.legal),
        lambda states: states == 0,
        GibbsPolicy(features.shape[2]),
        n_cycles,
        n_chains=500,
        baseline=baseline,
    )


def test_per_cycle_estimates_agree_with_exact_cycle_statistics():
    mdp, features = single_action_recurrent_mdp()
    w = torch.tensor([0.5, -0.3, 0.8, 0.1], dtype=torch.float64)
    truth = exact.cycle(mdp, features, w, recurrent=0)
    estimate = estimator(mdp, features, 40_000)(w, generator=generator(31))
    assert estimate.info["cycles"] >= 40_000
    for name in ("objective", "gradient", "h2", "d2", "fisher", "h1"):
        value, error = getattr(estimate, name), getattr(estimate.stderr, name)
        target = getattr(truth, name)
        mask = error > 0  # the policy has no parameters at s*, so some entries are exactly 0
        z = (value - target)[mask] / error[mask]
        assert z.abs().max() < 4, f"{name}: max |z| = {z.abs().max():.2f}"
        assert ((value - target)[~mask].abs() < 1e-12).all()
    assert torch.linalg.eigvalsh(estimate.h2).max() <= 1e-12


def test_baseline_variant_targets_the_average_reward_gradient():
    """With R - eta_hat, Delta1 per cycle estimates E[T] grad eta (renewal-reward theorem)."""
    mdp, features = single_action_recurrent_mdp()
    w = torch.tensor([0.5, -0.3, 0.8, 0.1], dtype=torch.float64)
    estimate = estimator(mdp, features, 40_000, baseline=True)(w, generator=generator(32))
    eta = exact.average_reward(mdp, features, w)
    cycle = exact.cycle(mdp, features, w, recurrent=0)
    expected_length = cycle.objective / eta  # renewal-reward: J = eta E[T]
    target = expected_length * grad(lambda v: exact.average_reward(mdp, features, v))(w)
    z = (estimate.gradient - target) / estimate.stderr.gradient
    assert z.abs().max() < 4, f"max |z| = {z.abs().max():.2f}"
    assert abs(estimate.info["average_reward"] - eta.item()) < 0.01
    assert abs(estimate.info["cycle_length"] - expected_length.item()) < 0.05
    # and it is not the per-cycle gradient of the no-baseline estimator
    assert ((estimate.gradient - cycle.gradient) / estimate.stderr.gradient).abs().max() > 4


def test_h1_prime_traces_score_outer_products_not_the_outer_product_of_the_trace():
    """H1' sums s_tau s_tau^T weighted by the reward still to come; the nearest neighbour, the
    outer product of the summed scores Phi1 Phi1^T, estimates H - H2 = H1' + H12 + H12^T instead.
    At this policy H12 is 11% of H1' and the estimate tells the two apart."""
    mdp, features = single_action_recurrent_mdp(3)
    w = torch.tensor([0.7579127107658485, 0.25229521138719657, 1.5312041904426041,
                      1.991251007911241], dtype=torch.float64)  # fmt: skip
    truth = exact.cycle(mdp, features, w, recurrent=0)
    estimate = estimator(mdp, features, 40_000)(w, generator=generator(32))
    mask = estimate.stderr.h1 > 0
    z = lambda target: ((estimate.h1 - target)[mask] / estimate.stderr.h1[mask]).abs().max()  # noqa: E731
    assert z(truth.h1) < 4
    assert z(truth.hessian - truth.h2) > 10
