"""Exact statistics of a linear-Gaussian policy on a linear-Gaussian system with an unnormalised
Gaussian reward: the arm experiment's oracle (supplement 6.7), with no sampling.

System: s_1 ~ N(0, S0); s_{t+1} = A s_t + B a_t + xi, xi ~ N(0, Sigma); a_t ~ N(K s_t + m,
sigma^2 I); reward R(z) = exp(-1/2 (z - z*)^T P (z - z*)) on z = (s, a), t = 1..H.

    U(w) = sum_t E[R(z_t)], with the Gaussian marginals z_t ~ N(mu_t, C_t) in closed form:
    E[R(z_t)] = det(I + C_t P)^-1/2 exp(-1/2 d_t^T (C_t + P^-1)^-1 d_t), d_t = mu_t - z*.
    On the data path U, its gradient (a hand-written adjoint) and the pair moments below come
    from one compiled pass (pgn.estimators.gaussian_kernel, `compiled`), the Hessian from complex
    steps through it (`compiled_hessian`). The torch program (`marginals` and `objective` of
    pgn.estimators.gaussian_marginals, `reward_weighted_moments` here, autograd and torch.func
    on them) is their test oracle.

H2, the Fisher and the EM objective need E_{p(z_tau, z_t)}[R(z_t) f(z_tau)] for every pair
tau <= t (paper-notes 1.2: Q_tau = sum_{t >= tau} E[R_t | z_tau]). z_t depends linearly on z_tau
(z_{k+1} = F z_k + f + noise, F = [[A, B], [K A, K B]]), so Cov(z_t, z_tau) = F^(t-tau) C_tau, and
multiplying the pair's joint Gaussian by the reward factor of z_t gives, in closed form, the weight
E[R(z_t)] times a Gaussian over z_tau (a Kalman update with z* observed through noise P^-1). Every
f needed (log pi, its gradient and Hessian) is quadratic in z for a linear-Gaussian policy, so the
whole reward-weighted mixture is represented exactly by its total weight and first two moments,
and those by 2 dim(z) sigma points: a WeightedLikelihood whose value is EM's Q(w, w_k) exactly,
whose gradient and Hessian at w_k are grad U and H2, and whose maximiser is the exact M-step.

Everything carries an optional leading batch dimension B over problem instances (`gaussian_batch`,
the lanes of a training job); `gaussian` is the same code on one instance. `needs` limits the
curvatures computed to those a direction reads (pgn.core.statistics.needs).
"""

from __future__ import annotations

import numpy as np
import torch

from pgn.core.statistics import Statistics
from pgn.estimators.gaussian_kernel import exact_batch
from pgn.estimators.gaussian_marginals import (
    LinearGaussianProblem,
    _gains,
    expected_rewards,
    marginals,
)
from pgn.estimators.likelihood import WeightedLikelihood
from pgn.policies.gaussian import LinearGaussianPolicy


def _eigh_each(symmetric: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """torch.linalg.eigh of (..., n, n), one matrix per call: a batched call can differ from a
    single one in the last bits, and a lane must give its run alone bit for bit (pgn.tasks.batch).
    Returns eigenvalues (..., n) and eigenvectors (..., n, n)."""
    n = symmetric.shape[-1]
    parts = [torch.linalg.eigh(matrix) for matrix in symmetric.reshape(-1, n, n)]
    values = torch.stack([v for v, _ in parts]).reshape(symmetric.shape[:-1])
    return values, torch.stack([q for _, q in parts]).reshape(symmetric.shape)


def _sigma_points(weight, first, second):
    """2n points and weights whose weighted sums of any quadratic f equal the mixture's: total
    weight (...), first moment (..., n), second moment (..., n, n) -> (points (..., 2n, n),
    weights (..., 2n)); an empty mixture (no reward anywhere) gets zero weights."""
    n = first.shape[-1]
    empty = ~(weight > 0)
    safe = torch.where(empty, torch.ones_like(weight), weight)
    mean = first / safe[..., None]
    cov = second / safe[..., None, None] - mean.unsqueeze(-1) * mean.unsqueeze(-2)
    eig, vec = _eigh_each(0.5 * (cov + cov.mT))
    root = vec * torch.sqrt(torch.clamp(eig, min=0) * n).unsqueeze(-2)  # columns sqrt(n) L_i
    points = torch.cat([mean.unsqueeze(-2) + root.mT, mean.unsqueeze(-2) - root.mT], -2)
    points = torch.where(empty[..., None, None], torch.zeros_like(points), points)
    weights = torch.where(empty, torch.zeros_like(weight), weight / (2 * n))
    return points, weights[..., None].expand(*weight.shape, 2 * n)


def reward_weighted_moments(problem, means, covs, closed_loop):
    """sum over pairs tau <= t of E[R(z_t)] and its moments of z_tau: ((...), (..., n_z),
    (..., n_z, n_z)), by the O(H) backward recursion: with u_t = (C_t + P^-1)^-1 (z* - mu_t),
    G_t = (C_t + P^-1)^-1 and w_t = E[R(z_t)], the sums over t >= tau (k = t - tau) of w_t,
    w_t F'^k u_t and w_t F'^k (u_t u_t' - G_t) F^k obey W_tau = w_tau + W_{tau+1}, b_tau =
    w_tau u_tau + F' b_{tau+1}, D_tau = w_tau (u_tau u_tau' - G_tau) + F' D_{tau+1} F: a
    smoother's backward pass. Pair (tau, t) contributes mean mu_tau + C_tau F'^k u_t and
    covariance C_tau - C_tau F'^k G_t F^k C_tau."""
    rewards = expected_rewards(problem, means, covs)
    gains = _gains(problem, covs)
    innovation = (gains @ (problem.target.unsqueeze(-2) - means).unsqueeze(-1)).squeeze(-1)
    # Only b and D recur; every other term is formed for all tau at once after the pass.
    # The pass is a chain of 9 x 9 products: numpy's per-call cost is a fraction of torch's.
    F, w, u, G, C, mu = (x.numpy() for x in (closed_loop, rewards, innovation, gains, covs, means))
    Ft = np.swapaxes(F, -1, -2)
    outer = lambda x, y: x[..., :, None] * y[..., None, :]  # noqa: E731
    reward_u = w[..., None] * u  # (..., H, n): w_t u_t
    reward_uu = w[..., None, None] * (outer(u, u) - G)  # (..., H, n, n)
    b, D = np.zeros_like(reward_u), np.zeros_like(reward_uu)
    b[..., -1, :], D[..., -1, :, :] = reward_u[..., -1, :], reward_uu[..., -1, :, :]
    for tau in range(mu.shape[-2] - 2, -1, -1):
        b[..., tau, :] = reward_u[..., tau, :] + (Ft @ b[..., tau + 1, :, None])[..., 0]
        D[..., tau, :, :] = reward_uu[..., tau, :, :] + Ft @ D[..., tau + 1, :, :] @ F
    total = np.flip(np.cumsum(np.flip(w, -1), -1), -1)  # (..., H): W_tau = sum_{t >= tau} w_t
    # where an instance has no reward from tau on (covariances overflowing) it adds nothing:
    # its inf * 0 products are formed and discarded
    live = total > 0
    with np.errstate(invalid="ignore", over="ignore"):
        shift = (C @ b[..., None])[..., 0]  # (..., H, n): C_tau b_tau
        first = total[..., None] * mu + shift
        second = total[..., None, None] * (C + outer(mu, mu)) + C @ D @ C
        second = second + outer(mu, shift) + outer(shift, mu)
    weight = np.where(live, total, 0.0).sum(-1)
    first = np.where(live[..., None], first, 0.0).sum(-2)
    second = np.where(live[..., None, None], second, 0.0).sum(-3)
    return tuple(torch.as_tensor(x, dtype=means.dtype) for x in (weight, first, second))


def pair_gaussians(problem, means, covs, closed_loop):
    """Every pair tau <= t of one instance as a weighted Gaussian over z_tau: weights E[R(z_t)]
    (pairs,), means (pairs, n), covariances (pairs, n, n); the reward-weighted mixture of the
    module's docstring, one component per pair (H (H + 1) / 2 of them)."""
    H, n = means.shape
    rewards = expected_rewards(problem, means, covs)
    # a spread singular in float64 (a diverged loop's covariance swamps the reward's): NaN, so a
    # deterministic run ends by name (curvature_not_finite) rather than by a LAPACK error
    spread_inv, singular = torch.linalg.inv_ex(covs + torch.linalg.inv(problem.precision))
    spread_inv = torch.where((singular > 0)[:, None, None], torch.nan, spread_inv)
    innovation = spread_inv @ (problem.target - means).unsqueeze(-1)  # (H, n, 1)
    powers = [torch.eye(n, dtype=means.dtype)]
    for _ in range(H - 1):
        powers.append(closed_loop @ powers[-1])
    powers = torch.stack(powers)  # (H, n, n): F^k
    tau, t = torch.triu_indices(H, H)  # every pair tau <= t
    cross = powers[t - tau] @ covs[tau]  # Cov(z_t, z_tau): (pairs, n, n)
    mean = means[tau] + (cross.transpose(1, 2) @ innovation[t]).squeeze(-1)
    cov = covs[tau] - cross.transpose(1, 2) @ spread_inv[t] @ cross
    return rewards[t], mean, cov


def reward_weighted_moments_pairwise(problem, means, covs, closed_loop):
    """The same sums as reward_weighted_moments for one instance, pair by pair, O(H^2): its
    test oracle."""
    w, mean, cov = pair_gaussians(problem, means, covs, closed_loop)
    second = cov + mean.unsqueeze(-1) * mean.unsqueeze(-2)
    return w.sum(), (w[:, None] * mean).sum(0), (w[:, None, None] * second).sum(0)


def _quadratic_scores(policy: LinearGaussianPolicy, params: torch.Tensor) -> torch.Tensor:
    """The policy's score as quadratic forms in y = (eps, s, 1), eps = a - K s - m: W (d, n_y,
    n_y) with grad log pi = (y^T W_p y)_p: eps_i s_j / sigma^2 for K_ij, eps_i / sigma^2 for m_i,
    |eps|^2 / sigma^2 - n_a for rho (pgn.policies.gaussian)."""
    na, ns = policy.n_actions, policy.n_states
    ny, const = na + ns + 1, na + ns
    precision = torch.exp(-2 * params[-1])
    W = torch.zeros(policy.n_params, ny, ny, dtype=params.dtype)
    gains = torch.arange(na * ns)  # K_ij (row-major), then m_i
    W[gains, gains // ns, na + gains % ns] = precision
    W[na * ns + torch.arange(na), torch.arange(na), const] = precision
    W[-1, torch.arange(na), torch.arange(na)] = precision
    W[-1, const, const] = -na
    return W


def h1_prime(problem, policy, params, means, covs, closed_loop) -> torch.Tensor:
    """H1' = E_{p_gamma Q}[grad log pi grad^T log pi] of one instance, exactly: (d, d).

    The score is quadratic in z, so H1' needs the mixture's fourth moments, which its first two
    (the sigma points) do not determine; it is summed pair by pair instead (pair_gaussians,
    O(H^2)). With y = (eps, s, 1) Gaussian in each pair, E[y_a y_b y_c y_d] = A_ab A_cd + A_ac A_bd
    + A_ad A_bc - 2 mu_a mu_b mu_c mu_d (A = E[y y^T]; Isserlis), so the weighted fourth moments
    are two (n_y^2 x n_y^2) Gram matrices over pairs, and H1' = W M W^T (_quadratic_scores)."""
    w, mean, cov = pair_gaussians(problem, means, covs, closed_loop)
    gain, offset, _ = policy.unflatten(params)
    ns, na = policy.n_states, policy.n_actions
    to_y = torch.cat(  # (eps, s) = T z + (-m, 0)
        [torch.cat([-gain, torch.eye(na, dtype=params.dtype)], 1),
         torch.cat([torch.eye(ns, dtype=params.dtype), torch.zeros(ns, na, dtype=params.dtype)], 1)]
    )  # fmt: skip
    shift = torch.cat([-offset, torch.zeros(ns, dtype=params.dtype)])
    mu = torch.cat([mean @ to_y.T + shift, torch.ones_like(w)[:, None]], 1)  # (pairs, n_y)
    ny = mu.shape[1]
    sigma = torch.zeros(len(w), ny, ny, dtype=params.dtype)
    sigma[:, :-1, :-1] = to_y @ cov @ to_y.T
    outer = mu[:, :, None] * mu[:, None, :]
    second = (sigma + outer).reshape(len(w), -1)
    plain = (second.T * w) @ second  # sum_p w_p vec(A_p) vec(A_p)^T
    means4 = (outer.reshape(len(w), -1).T * w) @ outer.reshape(len(w), -1)
    A4, mu4 = plain.reshape(ny, ny, ny, ny), means4.reshape(ny, ny, ny, ny)
    moments = A4 + A4.permute(0, 2, 1, 3) + A4.permute(0, 2, 3, 1) - 2 * mu4
    W = _quadratic_scores(policy, params).reshape(policy.n_params, -1)
    return W @ moments.reshape(ny * ny, ny * ny) @ W.T


def compiled(
    problem: LinearGaussianProblem,
    params: torch.Tensor,
    *,
    with_gradient: bool = True,
    with_moments: bool = False,
    check: bool = True,
) -> dict:
    """From the compiled pass (pgn.estimators.gaussian_kernel) at params (..., d): U (...), the
    state moments summed over t (state_mean (..., n_s), state_second (..., n_s, n_s)), with_gradient
    the gradient (..., d) (else None), and with_moments (which implies the gradient) the
    reward-weighted pair moments (weight (...), first (..., n_z), second (..., n_z, n_z); else
    None). With check, raises ValueError where U or its gradient is not finite (an unstable loop
    overflowing float64)."""
    d = params.shape[-1]
    flat = params.detach().reshape(-1, d).numpy().astype(np.float64, copy=True)
    want = 2 if with_moments else 1 if with_gradient else 0
    names = ("U", "gradient", "weight", "first", "second", "state_mean", "state_second")
    *values, largest = exact_batch(*problem.arrays(len(flat)), flat, want)
    shape = tuple(params.shape[:-1])
    parts = {
        n: torch.from_numpy(v).reshape(shape + v.shape[1:])
        for n, v in zip(names, values, strict=True)
    }
    finite = np.isfinite(values[0]) & (np.isfinite(values[1]).all(-1) | (want == 0))
    if check and not finite.all():
        where = "" if params.dim() == 1 else f" (instances {np.flatnonzero(~finite).tolist()})"
        raise ValueError(
            f"exact_gaussian: U or its gradient is not finite at these parameters{where}"
            f": the closed loop A + B K is so unstable (covariances up to "
            f"{largest[~finite].max():.3g}) that float64 overflows; U is 0 to machine precision"
        )
    if want == 0:
        parts["gradient"] = None
    if want < 2:
        parts.update(weight=None, first=None, second=None)
    return parts


def compiled_hessian(problem: LinearGaussianProblem, params: torch.Tensor) -> torch.Tensor:
    """The Hessian of U at params (..., d): (..., d, d), by complex steps through the compiled
    gradient: column j is Im grad U(w + i h e_j) / h, exact to rounding (no difference is taken,
    so h can be tiny; Squire & Trapp 1998). d complex gradients per instance, in one pass; the
    torch program's Hessian (forward over reverse) is its test oracle. h = 1e-200: h times every
    intermediate's derivative must stay far below the intermediate itself (1e-100 failed under
    an unstable loop, whose covariances reach 1e127 with derivatives far larger), and h times the
    Hessian's entries must stay above float64's subnormal range (1e-308): entries down to ~1e-90
    keep full precision, against U ~ 1e-20 to 1e-30 at the supplement's flat starts."""
    d = params.shape[-1]
    flat = params.detach().reshape(-1, d).numpy().astype(np.complex128)
    n = len(flat)
    *fields, horizon = problem.arrays(n)
    steps = (flat[:, None, :] + 1j * _COMPLEX_STEP * np.eye(d)).reshape(n * d, d)
    repeated = [np.repeat(x, d, axis=0) for x in fields]
    gradients = exact_batch(*repeated, horizon, steps, 1)[1]  # (n d, d): row (i, j) is column j
    columns = gradients.imag.reshape(n, d, d) / _COMPLEX_STEP
    return torch.from_numpy(np.ascontiguousarray(columns.transpose(0, 2, 1))).reshape(
        *params.shape, d
    )


_COMPLEX_STEP = 1e-200


def _exact(problem: LinearGaussianProblem, params: torch.Tensor, needs: frozenset) -> dict:
    """The exact quantities `needs` asks for (of pgn.core.statistics.CURVATURES) at params (..., d),
    batched as params is, each None if not asked for: U (...) and the gradient (..., d) always,
    H2 and its diagonal, the Fisher (..., d, d) in closed form from the moments, the
    reward-weighted sigma points of (s, a) and their weights (EM's objective), the Hessian and
    H1' (..., d, d) (an O(H^2) pass per instance: only for the Gauss-Newton methods)."""
    policy = LinearGaussianPolicy(problem.n_states, problem.n_actions)
    pair_moments = bool(needs & {"h2", "d2", "likelihood", "h1"})
    parts = compiled(problem, params, with_moments=pair_moments)
    moments = parts["weight"], parts["first"], parts["second"]
    h2 = policy.expected_hessian(params, *moments) if needs & {"h2", "d2"} else None
    fisher = None
    if "fisher" in needs:
        horizon = torch.full_like(parts["U"], float(problem.horizon))
        fisher = policy.expected_fisher(params, horizon, parts["state_mean"], parts["state_second"])
    h1 = None
    if "h1" in needs:  # one instance at a time: an O(H^2) pass each
        means, covs, closed_loop = marginals(problem, policy, params)
        d, H, n = params.shape[-1], problem.horizon, means.shape[-1]
        rows = zip(
            params.reshape(-1, d),
            means.reshape(-1, H, n),
            covs.reshape(-1, H, n, n),
            closed_loop.reshape(-1, n, n),
            strict=True,
        )
        h1 = torch.stack(
            [h1_prime(problem.instance(i), policy, *row) for i, row in enumerate(rows)]
        ).reshape(*params.shape, d)
    return {
        "U": parts["U"],
        "gradient": parts["gradient"],
        "h2": h2,
        "d2": None if h2 is None else torch.diagonal(h2, dim1=-2, dim2=-1).clone(),
        "fisher": fisher,
        # (..., 2 n_z, n_z), (..., 2 n_z)
        "pairs": _sigma_points(*moments) if "likelihood" in needs else None,
        "hessian": compiled_hessian(problem, params) if "hessian" in needs else None,
        "h1": h1,
    }


def _statistics(policy: LinearGaussianPolicy, U, gradient, h2, d2, fisher, pairs, hessian, h1):
    """One instance's Statistics from its entries of _exact."""
    likelihood = None
    if pairs is not None:
        points, weights = pairs
        obs, actions = points[:, : policy.n_states], points[:, policy.n_states :]
        likelihood = WeightedLikelihood(policy, obs, actions, weights)
    return Statistics(
        objective=U,
        gradient=gradient,
        h2=h2,
        d2=d2,
        fisher=fisher,
        hessian=hessian,
        h1=h1,
        likelihood=likelihood,
    )


def _needs(with_hessian: bool, with_h1: bool) -> frozenset:
    """Everything but the two costly curvatures, and those as asked."""
    return frozenset({"h2", "d2", "fisher", "likelihood"}) | {
        name for name, wanted in (("hessian", with_hessian), ("h1", with_h1)) if wanted
    }


def gaussian(
    problem: LinearGaussianProblem, params: torch.Tensor, *, with_hessian=True, with_h1=False
):
    """Exact Statistics of U at params (d,), the policy LinearGaussianPolicy(n_s, n_a)."""
    policy = LinearGaussianPolicy(problem.n_states, problem.n_actions)
    policy.check_params(params)
    return _statistics(policy, **_exact(problem, params, _needs(with_hessian, with_h1)))


def gaussian_batch(
    problem: LinearGaussianProblem,
    params: torch.Tensor,
    *,
    needs: frozenset | None = None,
) -> list[Statistics]:
    """Exact Statistics of U for each row of params (B, d), as one batched tensor program;
    `problem` is batched (B instances, LinearGaussianProblem.stack) or shared by every row.
    needs (pgn.core.statistics.CURVATURES) limits the curvatures computed (the others are None);
    None: all of them but H1' (an O(H^2) pass per instance)."""
    policy = LinearGaussianPolicy(problem.n_states, problem.n_actions)
    if params.dim() != 2 or params.shape[1] != policy.n_params:
        raise ValueError(
            f"gaussian_batch expects params of shape (B, {policy.n_params}), "
            f"got {tuple(params.shape)}"
        )
    parts = _exact(problem, params, _needs(True, False) if needs is None else needs)
    row = lambda x, i: None if x is None else x[i]  # noqa: E731
    pairs = parts.pop("pairs")
    return [
        _statistics(
            policy,
            **{name: row(value, i) for name, value in parts.items()},
            pairs=None if pairs is None else tuple(x[i] for x in pairs),
        )
        for i in range(params.shape[0])
    ]
