"""The arm's exact Gaussian oracle against Monte Carlo, finite differences, its own pairwise
definition and the sampling estimator."""

import numpy as np
import pytest
import torch
from torch.func import grad

from pgn.core.seeds import generator
from pgn.envs.linear_gaussian import LinearGaussianEnv
from pgn.estimators import ForwardSampling
from pgn.estimators.exact_gaussian import (
    LinearGaussianProblem,
    compiled,
    gaussian,
    gaussian_batch,
    h1_prime,
    marginals,
    pair_gaussians,
    reward_weighted_moments,
    reward_weighted_moments_pairwise,
)
from pgn.estimators.gaussian_marginals import objective
from pgn.policies import LinearGaussianPolicy
from pgn.tasks.arm import ArmEnvConfig, initial_policy, random_problem

f64 = torch.float64
POLICY = LinearGaussianPolicy(6, 3)
EYE = torch.eye(22, dtype=f64)


def instance(seed=0, horizon=100, near=True):
    """A random arm problem, and a policy that reaches its target (so U is not ~0) or the
    supplement's random initial policy."""
    env = ArmEnvConfig(horizon=horizon)
    problem = random_problem(env, generator(seed))
    if not near:
        return problem, initial_policy(env, generator(seed + 1))
    gain = torch.zeros(3, 6, dtype=f64)
    for i in range(3):
        gain[i, i], gain[i, 3 + i] = -4.0, -3.0
    offset = 4.0 * problem.target[:3]  # steady state q = q*
    return problem, POLICY.flatten(gain, offset, torch.tensor(-0.5, dtype=f64))


def test_objective_matches_monte_carlo():
    problem, w = instance(horizon=40)
    env = LinearGaussianEnv(problem)
    sampler = ForwardSampling(env, lambda s: s, POLICY, 40, 20000)
    returns = sampler.returns(w, generator(3))
    error = returns.std() / len(returns) ** 0.5
    assert abs(returns.mean() - objective(problem, POLICY, w)) < 4 * error
    assert objective(problem, POLICY, w) > 0.01  # not a vanishing U (random policies: ~1e-11)


def test_gradient_matches_finite_differences_and_the_em_machinery():
    problem, w = instance(horizon=30)
    stats = gaussian(problem, w)
    U = lambda v: objective(problem, POLICY, v)  # noqa: E731
    eps = 1e-6
    fd = torch.stack(
        [(U(w + eps * e) - U(w - eps * e)) / (2 * eps) for e in torch.eye(22, dtype=f64)]
    )
    torch.testing.assert_close(stats.gradient, fd, rtol=1e-6, atol=1e-8)
    torch.testing.assert_close(stats.likelihood.gradient(w), stats.gradient, rtol=1e-10, atol=1e-13)
    torch.testing.assert_close(stats.likelihood.hessian(w), stats.h2, rtol=1e-10, atol=1e-12)


def test_full_hessian_matches_finite_differences_of_the_gradient():
    problem, w = instance(horizon=20)
    stats = gaussian(problem, w)
    g = grad(lambda v: objective(problem, POLICY, v))
    eps = 1e-5
    fd = torch.stack(
        [(g(w + eps * e) - g(w - eps * e)) / (2 * eps) for e in torch.eye(22, dtype=f64)]
    )
    torch.testing.assert_close(stats.hessian, fd, rtol=1e-5, atol=1e-7)


def test_backward_recursion_equals_the_pairwise_sums():
    problem, w = instance(horizon=25)
    parts = marginals(problem, POLICY, w)
    fast = reward_weighted_moments(problem, *parts)
    slow = reward_weighted_moments_pairwise(problem, *parts)
    for a, b in zip(fast, slow, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-11, atol=1e-14)


def test_sampled_estimates_lie_within_four_standard_errors():
    problem, w = instance(horizon=15)
    truth = gaussian(problem, w, with_hessian=True, with_h1=True)
    sampler = ForwardSampling(LinearGaussianEnv(problem), lambda s: s, POLICY, 15, 20000)
    estimate = sampler(w, generator=generator(5))
    for name in ("objective", "gradient", "h2", "fisher", "hessian", "h1"):
        error = getattr(estimate.stderr, name)
        z = (getattr(estimate, name) - getattr(truth, name)) / torch.where(error > 0, error, 1)
        assert z.abs().max() < 4, f"{name}: max |z| = {z.abs().max():.2f}"


@pytest.mark.parametrize("seed", range(4))
def test_em_m_step_never_decreases_the_objective(seed):
    problem, w = instance(seed=seed, horizon=50, near=seed % 2 == 0)
    for _ in range(3):
        stats = gaussian(problem, w, with_hessian=False)
        target, _ = stats.likelihood.maximise(w)
        assert objective(problem, POLICY, target) >= stats.objective * (1 - 1e-12)
        w = target


def test_an_unstable_closed_loop_gives_finite_statistics():
    """Positive position gains make the loop explode (covariances beyond 1e16 over H = 100):
    every statistic stays finite."""
    problem, w = instance(horizon=100)
    gain, offset, rho = POLICY.unflatten(w)
    unstable = POLICY.flatten(gain.abs() * 10, offset, rho)
    stats = gaussian(problem, unstable)
    for name in ("objective", "gradient", "h2", "fisher", "hessian"):
        assert torch.isfinite(getattr(stats, name)).all(), name
    assert marginals(problem, POLICY, unstable)[1].abs().max() > 1e16


def test_the_compiled_pass_equals_the_torch_program():
    """pgn.estimators.gaussian_kernel (forward recursion, hand-written adjoint, moments) against
    the torch program it replaces on the data path (doubling powers, autograd, the numpy
    backward recursion), to 1e-10 of each quantity's scale: near the target, at the supplement's
    flat random starts (U ~ 1e-20) and under a closed loop unstable enough that the later
    rewards underflow. Under that loop the pair moments are posterior covariances formed as
    differences of terms up to 1e102 (D_tau carries F'^k ... F^k), and the two routes (doubling
    powers against a step-by-step recursion) keep different digits: 1e-3 there, as in the
    batching test below. U alone and U with the gradient agree bit for bit (the deterministic
    trainer hands one to the other)."""
    problem, w = instance(seed=5, horizon=80)
    gain, offset, rho = POLICY.unflatten(w)
    cases = [instance(seed=s, horizon=80, near=s % 2 == 0) for s in range(4)]
    cases.append((problem, POLICY.flatten(gain.abs() * 10, offset, rho)))
    for i, (problem, w) in enumerate(cases):
        loose = 1e-3 if i == 4 else 1e-10
        leaf = w.clone().requires_grad_(True)
        U = objective(problem, POLICY, leaf)
        (expected_gradient,) = torch.autograd.grad(U, leaf)
        means, covs, loop = marginals(problem, POLICY, w)
        weight, first, second = reward_weighted_moments(problem, means, covs, loop)
        parts = compiled(problem, w, with_moments=True)
        within(parts["U"], U.detach())
        within(parts["gradient"], expected_gradient)
        within(parts["weight"], weight)
        within(parts["first"], first, loose)
        within(parts["second"], second, loose)
        within(parts["state_mean"], means[:, :6].sum(0))
        within(
            parts["state_second"],
            (covs[:, :6, :6] + means[:, :6, None] * means[:, None, :6]).sum(0),
        )
        assert compiled(problem, w, with_moments=False)["U"].item() == parts["U"].item()


def test_the_compiled_gradient_stays_finite_where_the_covariances_overflow():
    """Gains 1000 times too large: the later covariances overflow to inf, where the torch
    program's gradient is 0 * inf = nan. The compiled adjoint starts at the last nonzero reward,
    so its gradient is finite and matches central differences of U (to 1e-5, U ~ 1e-25)."""
    problem, w = instance(horizon=100)
    gain, offset, rho = POLICY.unflatten(w)
    unstable = POLICY.flatten(gain.abs() * 1000, offset, rho)
    assert not torch.isfinite(marginals(problem, POLICY, unstable)[1]).all()
    gradient = compiled(problem, unstable)["gradient"]
    U = lambda v: compiled(problem, v, with_gradient=False)["U"]  # noqa: E731
    eps = 1e-6
    fd = torch.stack([(U(unstable + eps * e) - U(unstable - eps * e)) / (2 * eps) for e in EYE])
    within(gradient, fd, 1e-5)


def test_initial_policies_are_stable_per_link():
    env = ArmEnvConfig()
    w = initial_policy(env, generator(9))
    gain, offset, rho = POLICY.unflatten(w)
    assert (gain[:, :3] - torch.diag(torch.diagonal(gain[:, :3]))).abs().max() == 0
    assert (gain[:, 3:] - torch.diag(torch.diagonal(gain[:, 3:]))).abs().max() == 0
    assert 1 <= torch.exp(rho) <= 2 and offset.abs().max() <= 2
    for i in range(3):
        assert -400 <= gain[i, i] <= 40 and -50 <= gain[i, 3 + i] <= 10


def within(actual, expected, tolerance=1e-10):
    """Equal to `tolerance` relative to the quantity's scale (U ~ 1e-20 at a flat start)."""
    scale = expected.abs().max().item()
    torch.testing.assert_close(actual, expected, rtol=tolerance, atol=tolerance * scale)


def test_a_batch_of_instances_equals_the_instances_one_at_a_time():
    """gaussian_batch on 5 stacked instances (near-target policies, flat random starts and an
    unstable loop) against gaussian on each: U, gradient, Fisher and Hessian to 1e-10, the
    Hessian from batched Hessian-vector products also against torch.func.hessian. H2 and the EM
    M-step agree to 1e-10 near the target. At the flat starts and under the unstable loop, H2's
    noise entries are differences of large moments (residuals of actions ~1e2 against sigma ~1)
    whose round-off differs between the two routes by up to 1e-6 of H2's scale, and the M-step's
    weighted least squares is ill-conditioned enough to make that 1e-3: limits of float64, not
    of the batching."""
    pairs = [instance(seed=s, horizon=60, near=s % 2 == 0) for s in range(4)]
    problem, w = pairs[0]
    gain, offset, rho = POLICY.unflatten(w)
    pairs.append((problem, POLICY.flatten(gain.abs() * 10, offset, rho)))
    stacked = LinearGaussianProblem.stack([p for p, _ in pairs])
    params = torch.stack([w for _, w in pairs])
    together = gaussian_batch(stacked, params)
    for i, ((problem, w), batched) in enumerate(zip(pairs, together, strict=True)):
        alone = gaussian(problem, w)
        for name in ("objective", "gradient", "fisher", "hessian"):
            within(getattr(batched, name), getattr(alone, name))
        near = i % 2 == 0 and i < 4
        within(batched.h2, alone.h2, 1e-10 if near else 1e-6)
        within(alone.hessian, torch.func.hessian(lambda v, p=problem: objective(p, POLICY, v))(w))
        target, expected = batched.likelihood.maximise(w)[0], alone.likelihood.maximise(w)[0]
        if near:  # far from the target, the M-step's least squares is too ill-conditioned to say
            within(target, expected)
    with pytest.raises(ValueError, match=r"expects params of shape \(B, 22\), got \(22,\)"):
        gaussian_batch(stacked, w)


def test_an_instance_gives_the_same_bits_alone_as_in_any_chunk_of_lanes():
    """The compiled pass runs instances in chunks of WIDTH lanes: 11 instances (a chunk and a
    padded one; near-target, flat and unstable policies) give, row by row, the bits of each
    instance run alone, at every `want` and in complex arithmetic (the Hessian's route)."""
    from pgn.estimators.gaussian_kernel import WIDTH, exact_batch

    cases = [instance(seed=s, horizon=40, near=s % 3 == 0) for s in range(11)]
    gain, offset, rho = POLICY.unflatten(cases[4][1])
    cases[4] = (cases[4][0], POLICY.flatten(gain.abs() * 10, offset, rho))
    assert len(cases) % WIDTH != 0 and len(cases) > WIDTH
    stacked = LinearGaussianProblem.stack([p for p, _ in cases])
    params = torch.stack([w for _, w in cases]).numpy()
    for dtype in (np.float64, np.complex128):
        rows = params.astype(dtype)
        if dtype == np.complex128:
            rows[:, 5] += 1e-200j
        for want in (0, 1, 2):
            together = exact_batch(*stacked.arrays(len(rows)), rows, want)
            for i, (problem, _) in enumerate(cases):
                alone = exact_batch(*problem.arrays(1), rows[i : i + 1], want)
                for k, name in enumerate(("U", "gradient", "weight", "first", "second")):
                    assert np.array_equal(alone[k][0], together[k][i]), (dtype, want, i, name)


def test_h1_prime_equals_gauss_hermite_cubature_pair_by_pair():
    """H1' needs fourth moments of each pair's Gaussian (Isserlis); a product Gauss-Hermite rule
    of 7 points per dimension is exact for them on a small system (n_s = 2, n_a = 2, z in R^4)."""
    g = generator(8)
    problem = LinearGaussianProblem(
        A=torch.tensor([[1.0, 0.1], [0.0, 1.0]], dtype=f64),
        B=torch.tensor([[0.005, 0.002], [0.1, -0.05]], dtype=f64),
        initial=torch.diag(torch.tensor([0.04, 0.02], dtype=f64)),
        noise=torch.diag(torch.tensor([0.01, 0.03], dtype=f64)),
        target=torch.tensor([1.0, 0.0, 0.0, 0.0], dtype=f64),
        precision=torch.eye(4, dtype=f64) / 0.5,
        horizon=6,
    )
    policy = LinearGaussianPolicy(2, 2)
    w = torch.tensor([-2.0, -1.5, 0.3, 0.1, 2.0, 0.5, -0.3], dtype=f64)
    w = w + 0.1 * torch.randn(7, generator=g, dtype=f64)
    parts = marginals(problem, policy, w)
    exact = h1_prime(problem, policy, w, *parts)
    nodes, weights = np.polynomial.hermite_e.hermegauss(7)  # for N(0, 1)
    grid = torch.tensor(np.stack(np.meshgrid(*[nodes] * 4, indexing="ij"), -1).reshape(-1, 4))
    mass = torch.tensor(np.einsum("i,j,k,l->ijkl", *[weights] * 4).reshape(-1))
    mass = mass / mass.sum()
    total = torch.zeros(7, 7, dtype=f64)
    for weight, mean, cov in zip(*pair_gaussians(problem, *parts), strict=True):
        z = mean + grid @ torch.linalg.cholesky(cov).T
        score = policy.scores(w, z[:, :2], z[:, 2:])
        total += weight * (score.T * mass) @ score
    torch.testing.assert_close(exact, total, rtol=1e-10, atol=1e-14)
    assert exact.abs().max() > 1e-3  # a reward the policy reaches, not a sum of zeros


def test_a_singular_spread_gives_a_curvature_that_is_not_finite_not_a_lapack_error():
    """A diverged closed loop's covariance can swamp the reward's in float64, so that Cov(z_t) +
    R^-1 is singular at some t: H1' is then NaN (the trainer stops a deterministic run by name),
    where torch.linalg.inv would raise from deep inside LAPACK."""
    problem, w = instance(seed=3, horizon=8)
    means, covs, closed_loop = marginals(problem, POLICY, w)
    covs = covs.clone()
    huge = torch.zeros(9, 9, dtype=f64)
    huge[:2, :2] = 1e20  # rank one and 1e20 + R^-1 == 1e20: singular in float64
    covs[5] = huge
    weights, mean, cov = pair_gaussians(problem, means, covs, closed_loop)
    assert not torch.isfinite(cov).all() and torch.isfinite(weights[:3]).all()
    assert not torch.isfinite(h1_prime(problem, POLICY, w, means, covs, closed_loop)).all()
