"""Exact statistics of a linear-Gaussian policy on a linear-Gaussian system with an unnormalised
Gaussian reward: the arm experiment's oracle (supplement 6.7), with no sampling.

System: s_1 ~ N(0, S0); s_{t+1} = A s_t + B a_t + xi, xi ~ N(0, Sigma); a_t ~ N(K s_t + m,
sigma^2 I); reward R(z) = exp(-1/2 (z - z*)^T P (z - z*)) on z = (s, a), t = 1..H.

    U(w) = sum_t E[R(z_t)], with the Gaussian marginals z_t ~ N(mu_t, C_t) in closed form:
    E[R(z_t)] = det(I + C_t P)^-1/2 exp(-1/2 d_t^T (C_t + P^-1)^-1 d_t), d_t = mu_t - z*.
    gradient and hessian: autograd (torch.func) of that U.

H2, the Fisher and the EM objective need E_{p(z_tau, z_t)}[R(z_t) f(z_tau)] for every pair
tau <= t (paper-notes 1.2: Q_tau = sum_{t >= tau} E[R_t | z_tau]). z_t depends linearly on z_tau
(z_{k+1} = F z_k + f + noise, F = [[A, B], [K A, K B]]), so Cov(z_t, z_tau) = F^(t-tau) C_tau, and
multiplying the pair's joint Gaussian by the reward factor of z_t gives, in closed form, the weight
E[R(z_t)] times a Gaussian over z_tau (a Kalman update with z* observed through noise P^-1). Every
f needed (log pi, its gradient and Hessian) is quadratic in z for a linear-Gaussian policy, so the
whole reward-weighted mixture is represented exactly by its total weight and first two moments,
and those by 2 dim(z) sigma points: a WeightedLikelihood whose value is EM's Q(w, w_k) exactly,
whose gradient and Hessian at w_k are grad U and H2, and whose maximiser is the exact M-step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch.func import hessian

from pgn.estimators.likelihood import WeightedLikelihood
from pgn.policies.gaussian import LinearGaussianPolicy
from pgn.statistics import Statistics


@dataclass(frozen=True)
class LinearGaussianProblem:
    """A (n_s, n_s), B (n_s, n_a), initial (n_s, n_s), noise (n_s, n_s) covariances; target
    z* (n_s + n_a,), precision P (n_z, n_z) of the reward; horizon H."""

    A: torch.Tensor
    B: torch.Tensor
    initial: torch.Tensor
    noise: torch.Tensor
    target: torch.Tensor
    precision: torch.Tensor
    horizon: int

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def n_actions(self) -> int:
        return self.B.shape[1]


def _powers(matrix: torch.Tensor, count: int) -> torch.Tensor:
    """matrix^k for k = 0..count-1: (count, n, n), by doubling (log2(count) batched products)."""
    powers = torch.eye(matrix.shape[0], dtype=matrix.dtype).unsqueeze(0)
    step = matrix
    while powers.shape[0] < count:
        powers = torch.cat([powers, powers @ step])
        step = step @ step
    return powers[:count]


def marginals(problem: LinearGaussianProblem, policy: LinearGaussianPolicy, params):
    """mu (H, n_z), C (H, n_z, n_z) of z_t = (s_t, a_t), and the closed loop F (n_z, n_z).

    On the states, s_{t+1} ~ N(L s_t + B m, L S_t L^T + Q) with L = A + B K and Q = sigma^2 B B^T +
    Sigma, so with s_1 ~ N(0, S0): mu_t = sum_{k < t-1} L^k B m and S_t = L^(t-1) S0 L^(t-1)T +
    sum_{k < t-1} L^k Q L^kT. Powers by doubling and cumulative sums keep the autograd graph to
    a few dozen batched operations (a step-by-step loop made the backward pass 10 ms)."""
    gain, offset, rho = policy.unflatten(params)
    ns, na = problem.n_states, problem.n_actions
    variance = torch.exp(2 * rho)
    loop = problem.A + problem.B @ gain  # L (n_s, n_s)
    spread = variance * problem.B @ problem.B.T + problem.noise  # Q
    powers = _powers(loop, problem.horizon)  # (H, n_s, n_s)
    drift = powers @ (problem.B @ offset)  # (H, n_s): L^k B m
    state_means = torch.cat([torch.zeros(1, ns, dtype=params.dtype), drift[:-1].cumsum(0)])
    added = (powers @ spread @ powers.transpose(1, 2))[:-1].cumsum(0)  # sum_{k < t} L^k Q L^kT
    state_covs = powers @ problem.initial @ powers.transpose(1, 2)
    state_covs = state_covs + torch.cat([torch.zeros(1, ns, ns, dtype=params.dtype), added])
    lift = torch.cat([torch.eye(ns, dtype=params.dtype), gain], 0)  # (n_z, n_s)
    action_noise = torch.zeros(ns + na, ns + na, dtype=params.dtype)
    action_noise[ns:, ns:] = variance * torch.eye(na, dtype=params.dtype)
    shift = torch.cat([torch.zeros(ns, dtype=params.dtype), offset])
    means = state_means @ lift.T + shift
    covs = lift @ state_covs @ lift.T + action_noise
    return means, covs, lift @ torch.cat([problem.A, problem.B], 1)


def _whitened(problem, covs):
    """With P = L L^T, M_t = I + L^T C_t L (>= I) and its Cholesky factor: (L, factor (H, n, n),
    failed (H,)). Where the factorisation fails in floating point (covariances beyond ~1e16 under
    an unstable closed loop) the factor is replaced by I and `failed` says so."""
    root = torch.linalg.cholesky(problem.precision)
    inner = root.T @ covs @ root
    M = torch.eye(covs.shape[1], dtype=covs.dtype) + 0.5 * (inner + inner.transpose(1, 2))
    failed = torch.linalg.cholesky_ex(M.detach())[1] > 0
    eye = torch.eye(covs.shape[1], dtype=covs.dtype)
    return root, torch.linalg.cholesky(torch.where(failed[:, None, None], eye, M)), failed


def expected_rewards(problem, means, covs) -> torch.Tensor:
    """E[R(z_t)] for each t: (H,), in the symmetric form that stays finite when the covariances
    blow up: E[R(z_t)] = det(M_t)^-1/2 exp(-1/2 |chol(M_t)^-1 L^T d_t|^2), d_t = mu_t - z*. Where
    M_t cannot be factorised, E[R(z_t)] < det(M_t)^-1/2 is below 1e-30 and is taken as 0 (with
    zero gradient)."""
    root, factor, failed = _whitened(problem, covs)
    gap = torch.where(failed[:, None], torch.zeros_like(means), means - problem.target)
    projected = gap @ root  # (H, n): L^T d_t, zeroed where unused so no inf enters a gradient
    whitened = torch.linalg.solve_triangular(factor, projected.unsqueeze(-1), upper=False)
    log_det = 2 * torch.log(torch.diagonal(factor, dim1=1, dim2=2)).sum(1)
    values = torch.exp(-0.5 * log_det - 0.5 * (whitened.squeeze(-1) ** 2).sum(1))
    return torch.where(failed, torch.zeros_like(values), values)


def _gains(problem, covs) -> torch.Tensor:
    """(C_t + P^-1)^-1 = L M_t^-1 L^T for each t: (H, n, n) (0 where M_t cannot be factorised,
    as the reward weight is 0 there)."""
    root, factor, failed = _whitened(problem, covs)
    gains = root @ torch.cholesky_solve(root.T.expand(covs.shape[0], -1, -1), factor)
    return torch.where(failed[:, None, None], torch.zeros_like(gains), gains)


def objective(problem, policy, params) -> torch.Tensor:
    """U(w) = sum_t E[R(z_t)]: ()."""
    means, covs, _ = marginals(problem, policy, params)
    return expected_rewards(problem, means, covs).sum()


def _sigma_points(weight, first, second):
    """2n points and weights whose weighted sums of any quadratic f equal the mixture's:
    total weight (), first moment (n,), second moment (n, n) -> (points (2n, n), weights (2n,))."""
    n = first.shape[0]
    if not weight > 0:  # no reward anywhere: an empty mixture
        return torch.zeros(2 * n, n, dtype=first.dtype), torch.zeros(2 * n, dtype=first.dtype)
    mean = first / weight
    cov = second / weight - torch.outer(mean, mean)
    eig, vec = torch.linalg.eigh(0.5 * (cov + cov.T))
    root = vec * torch.sqrt(torch.clamp(eig, min=0) * mean.shape[0])  # columns sqrt(n) L_i
    points = torch.cat([mean + root.T, mean - root.T])
    return points, torch.full((points.shape[0],), weight / points.shape[0], dtype=mean.dtype)


def reward_weighted_moments(problem, means, covs, closed_loop):
    """sum over pairs tau <= t of E[R(z_t)] and its moments of z_tau: ((), (n_z,), (n_z, n_z)),
    by the O(H) backward recursion: with u_t = (C_t + P^-1)^-1 (z* - mu_t), G_t = (C_t +
    P^-1)^-1 and w_t = E[R(z_t)], the sums over t >= tau (k = t - tau) of w_t, w_t F'^k u_t and
    w_t F'^k (u_t u_t' - G_t) F^k obey W_tau = w_tau + W_{tau+1}, b_tau = w_tau u_tau +
    F' b_{tau+1}, D_tau = w_tau (u_tau u_tau' - G_tau) + F' D_{tau+1} F: a smoother's backward
    pass. Pair (tau, t) contributes mean mu_tau + C_tau F'^k u_t and covariance C_tau -
    C_tau F'^k G_t F^k C_tau."""
    rewards = expected_rewards(problem, means, covs)
    gains = _gains(problem, covs)
    innovation = (gains @ (problem.target - means).unsqueeze(-1)).squeeze(-1)  # (H, n)
    # The pass is a chain of 9 x 9 products: numpy's per-call cost is a fraction of torch's.
    F, w, u, G, C, mu = (x.numpy() for x in (closed_loop, rewards, innovation, gains, covs, means))
    n = mu.shape[1]
    total, b, D = 0.0, np.zeros(n), np.zeros((n, n))  # D: sum_t w_t F'^k (u_t u_t' - G_t) F^k
    weight, first, second = 0.0, np.zeros(n), np.zeros((n, n))
    for tau in range(mu.shape[0] - 1, -1, -1):
        total += w[tau]
        if total == 0:  # no reward from tau on (e.g. covariances overflowing): nothing to add
            continue
        b = w[tau] * u[tau] + F.T @ b
        D = w[tau] * (np.outer(u[tau], u[tau]) - G[tau]) + F.T @ D @ F
        shift = C[tau] @ b
        weight += total
        first += total * mu[tau] + shift
        second += total * (C[tau] + np.outer(mu[tau], mu[tau])) + C[tau] @ D @ C[tau]
        second += np.outer(mu[tau], shift) + np.outer(shift, mu[tau])
    return tuple(torch.as_tensor(x, dtype=means.dtype) for x in (weight, first, second))


def reward_weighted_moments_pairwise(problem, means, covs, closed_loop):
    """The same sums as reward_weighted_moments, pair by pair, O(H^2): its test oracle."""
    H, n = means.shape
    rewards = expected_rewards(problem, means, covs)
    spread_inv = torch.linalg.inv(covs + torch.linalg.inv(problem.precision))
    innovation = spread_inv @ (problem.target - means).unsqueeze(-1)  # (H, n, 1)
    powers = [torch.eye(n, dtype=means.dtype)]
    for _ in range(H - 1):
        powers.append(closed_loop @ powers[-1])
    powers = torch.stack(powers)  # (H, n, n): F^k
    tau, t = torch.triu_indices(H, H)  # every pair tau <= t
    cross = powers[t - tau] @ covs[tau]  # Cov(z_t, z_tau): (pairs, n, n)
    mean = means[tau] + (cross.transpose(1, 2) @ innovation[t]).squeeze(-1)
    cov = covs[tau] - cross.transpose(1, 2) @ spread_inv[t] @ cross
    w = rewards[t]
    second = cov + mean.unsqueeze(-1) * mean.unsqueeze(-2)
    return w.sum(), (w[:, None] * mean).sum(0), (w[:, None, None] * second).sum(0)


def gaussian(problem: LinearGaussianProblem, params: torch.Tensor, *, with_hessian=True):
    """Exact Statistics of U at params (d,), the policy LinearGaussianPolicy(n_s, n_a)."""
    policy = LinearGaussianPolicy(problem.n_states, problem.n_actions)
    policy.check_params(params)

    def value(w):
        means, covs, closed_loop = marginals(problem, policy, w)
        return expected_rewards(problem, means, covs).sum(), (means, covs, closed_loop)

    # torch.autograd: 2.7x faster than torch.func.grad through this recursion (BENCHMARKS.md)
    leaf = params.detach().clone().requires_grad_(True)
    U, (means, covs, closed_loop) = value(leaf)
    (gradient,) = torch.autograd.grad(U, leaf)
    U, means, covs, closed_loop = (x.detach() for x in (U, means, covs, closed_loop))
    if not (torch.isfinite(U) and torch.isfinite(gradient).all()):
        raise ValueError(
            "exact_gaussian: U or its gradient is not finite at these parameters: the closed "
            f"loop A + B K is so unstable (covariances up to {covs.abs().max().item():.3g}) that "
            "float64 overflows; U is 0 to machine precision here"
        )
    weight, first, second = reward_weighted_moments(problem, means, covs, closed_loop)
    points, weights = _sigma_points(weight, first, second)
    ns = problem.n_states
    obs, actions = points[:, :ns], points[:, ns:]
    h2 = torch.einsum("n,nij->ij", weights, policy.hessians(params, obs, actions))
    state_mean = means[:, :ns].sum(0)
    state_second = (covs[:, :ns, :ns] + means[:, :ns, None] * means[:, None, :ns]).sum(0)
    horizon = torch.tensor(float(problem.horizon), dtype=params.dtype)
    states, state_weights = _sigma_points(horizon, state_mean, state_second)
    fisher = torch.einsum("n,nij->ij", state_weights, policy.fisher(params, states))
    return Statistics(
        objective=U,
        gradient=gradient,
        h2=h2,
        d2=torch.diagonal(h2).clone(),
        fisher=fisher,
        hessian=hessian(lambda w: value(w)[0])(params) if with_hessian else None,
        likelihood=WeightedLikelihood(policy, obs, actions, weights),
    )
