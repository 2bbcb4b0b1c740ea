"""The linear-Gaussian system's forward pass: the problem (dynamics, noise, reward), the Gaussian
marginals z_t ~ N(mu_t, C_t) of state and action under a linear-Gaussian policy, and the expected
rewards that make U (supplement 6.7).

    mu_{t+1} = F mu_t + f, C_{t+1} = F C_t F^T + Q (z = (s, a), F = [[A, B], [K A, K B]])
    E[R(z_t)] = det(I + C_t P)^-1/2 exp(-1/2 d_t^T (C_t + P^-1)^-1 d_t), d_t = mu_t - z*
    U(w) = sum_t E[R(z_t)]

pgn.estimators.exact_gaussian builds every statistic on these; they carry an optional leading
batch dimension over problem instances.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import torch

from pgn.policies.gaussian import LinearGaussianPolicy


@dataclass(frozen=True)
class LinearGaussianProblem:
    """A (n_s, n_s), B (n_s, n_a), initial (n_s, n_s), noise (n_s, n_s) covariances; target
    z* (n_z,), precision P (n_z, n_z) of the reward, n_z = n_s + n_a; horizon H. Any tensor may
    carry a leading batch dimension B (one row per instance; see `stack`)."""

    A: torch.Tensor
    B: torch.Tensor
    initial: torch.Tensor
    noise: torch.Tensor
    target: torch.Tensor
    precision: torch.Tensor
    horizon: int

    @property
    def n_states(self) -> int:
        return self.A.shape[-1]

    @property
    def n_actions(self) -> int:
        return self.B.shape[-1]

    def instance(self, i: int) -> LinearGaussianProblem:
        """Row i of a batched problem (the problem itself if it is not batched)."""
        if self.A.dim() == 2:
            return self
        fields = ("A", "B", "initial", "noise", "target", "precision")
        return LinearGaussianProblem(
            **{f: getattr(self, f)[i] for f in fields}, horizon=self.horizon
        )

    @cached_property
    def _arrays(self) -> tuple:
        fields = [self.A, self.B, self.initial, self.noise, self.target]
        fields += [torch.linalg.inv(self.precision), torch.logdet(self.precision)]
        return tuple(x.detach().to(torch.float64).contiguous().numpy() for x in fields)

    def arrays(self, count: int) -> tuple:
        """The compiled pass's inputs for `count` parameter rows: A, B, initial, noise, target,
        P^-1 and log det P as float64 arrays with a leading dimension `count` (a batched problem
        has one row per instance), then H. They are the cached arrays themselves where the
        problem is batched: the pass only reads them."""
        if self.A.dim() == 3 and self.A.shape[0] != count:
            raise ValueError(
                f"LinearGaussianProblem: {self.A.shape[0]} instances but {count} parameter rows"
            )
        if self.A.dim() == 3:
            out = self._arrays
        else:  # one instance shared by every row
            out = tuple(np.repeat(x[None], count, axis=0) for x in self._arrays)
        return (*out, self.horizon)

    def rows(self, index: list[int]) -> LinearGaussianProblem:
        """The instances `index` of a batched problem, as a batched problem (sharing the compiled
        pass's inputs, which are computed once)."""
        fields = ("A", "B", "initial", "noise", "target", "precision")
        rows = LinearGaussianProblem(
            **{f: getattr(self, f)[index] for f in fields}, horizon=self.horizon
        )
        rows.__dict__["_arrays"] = tuple(x[index] for x in self._arrays)  # the cached_property
        return rows

    @staticmethod
    def stack(problems: list[LinearGaussianProblem]) -> LinearGaussianProblem:
        """B instances of one shape and horizon as one batched problem."""
        if len({(p.n_states, p.n_actions, p.horizon) for p in problems}) != 1:
            raise ValueError("LinearGaussianProblem.stack: instances differ in shape or horizon")
        fields = ("A", "B", "initial", "noise", "target", "precision")
        stacked = {f: torch.stack([getattr(p, f) for p in problems]) for f in fields}
        return LinearGaussianProblem(**stacked, horizon=problems[0].horizon)


def _powers(matrix: torch.Tensor, count: int) -> torch.Tensor:
    """matrix^k for k = 0..count-1: (..., n, n) -> (..., count, n, n), by doubling (log2(count)
    batched products)."""
    n = matrix.shape[-1]
    powers = torch.eye(n, dtype=matrix.dtype).expand(*matrix.shape[:-2], 1, n, n)
    step = matrix
    while powers.shape[-3] < count:
        powers = torch.cat([powers, powers @ step.unsqueeze(-3)], dim=-3)
        step = step @ step
    return powers[..., :count, :, :]


def marginals(problem: LinearGaussianProblem, policy: LinearGaussianPolicy, params):
    """mu (..., H, n_z), C (..., H, n_z, n_z) of z_t = (s_t, a_t), and the closed loop F
    (..., n_z, n_z), for params (..., d).

    On the states, s_{t+1} ~ N(L s_t + B m, L S_t L^T + Q) with L = A + B K and Q = sigma^2 B B^T +
    Sigma, so with s_1 ~ N(0, S0): mu_t = sum_{k < t-1} L^k B m and S_t = L^(t-1) S0 L^(t-1)T +
    sum_{k < t-1} L^k Q L^kT. Powers by doubling and cumulative sums keep the autograd graph to
    a few dozen batched operations (a step-by-step loop made the backward pass 10 ms)."""
    gain, offset, rho = policy.unflatten(params)
    ns, na, dtype = problem.n_states, problem.n_actions, params.dtype
    batch = params.shape[:-1]
    variance = torch.exp(2 * rho)[..., None, None]  # (..., 1, 1)
    loop = problem.A + problem.B @ gain  # L (..., n_s, n_s)
    spread = variance * problem.B @ problem.B.mT + problem.noise  # Q (..., n_s, n_s)
    powers = _powers(loop, problem.horizon)  # (..., H, n_s, n_s)
    drift = (powers @ (problem.B @ offset.unsqueeze(-1)).unsqueeze(-3)).squeeze(-1)  # L^k B m
    start = torch.zeros(*batch, 1, ns, dtype=dtype)
    state_means = torch.cat([start, drift[..., :-1, :].cumsum(-2)], -2)  # (..., H, n_s)
    added = (powers @ spread.unsqueeze(-3) @ powers.mT)[..., :-1, :, :].cumsum(-3)
    state_covs = powers @ problem.initial.unsqueeze(-3) @ powers.mT
    state_covs = state_covs + torch.cat([torch.zeros(*batch, 1, ns, ns, dtype=dtype), added], -3)
    eye = torch.eye(ns, dtype=dtype).expand(*batch, ns, ns)
    lift = torch.cat([eye, gain], -2)  # (..., n_z, n_s)
    on_actions = torch.cat([torch.zeros(ns, dtype=dtype), torch.ones(na, dtype=dtype)])
    action_noise = variance * torch.diag(on_actions)  # (..., n_z, n_z)
    shift = torch.cat([torch.zeros(*batch, ns, dtype=dtype), offset], -1)  # (..., n_z)
    means = state_means @ lift.mT + shift.unsqueeze(-2)
    covs = lift.unsqueeze(-3) @ state_covs @ lift.mT.unsqueeze(-3) + action_noise.unsqueeze(-3)
    closed_loop = lift @ torch.cat([problem.A, problem.B], -1).expand(*batch, ns, ns + na)
    return means, covs, closed_loop


def _whitened(problem, covs):
    """With P = L L^T, M_t = I + L^T C_t L (>= I) and its Cholesky factor: (L (..., 1, n, n),
    factor (..., H, n, n), failed (..., H)). Where the factorisation fails in floating point
    (covariances beyond ~1e16 under an unstable closed loop) the factor is replaced by I and
    `failed` says so."""
    root = torch.linalg.cholesky(problem.precision).unsqueeze(-3)
    inner = root.mT @ covs @ root
    eye = torch.eye(covs.shape[-1], dtype=covs.dtype)
    M = eye + 0.5 * (inner + inner.mT)
    failed = torch.linalg.cholesky_ex(M.detach())[1] > 0
    return root, torch.linalg.cholesky(torch.where(failed[..., None, None], eye, M)), failed


def expected_rewards(problem, means, covs) -> torch.Tensor:
    """E[R(z_t)] for each t: (..., H), in the symmetric form that stays finite when the
    covariances blow up: E[R(z_t)] = det(M_t)^-1/2 exp(-1/2 |chol(M_t)^-1 L^T d_t|^2), d_t =
    mu_t - z*. Where M_t cannot be factorised, E[R(z_t)] < det(M_t)^-1/2 is below 1e-30 and is
    taken as 0 (with zero gradient)."""
    root, factor, failed = _whitened(problem, covs)
    gap = means - problem.target.unsqueeze(-2)
    gap = torch.where(failed[..., None], torch.zeros_like(means), gap)
    projected = (gap.unsqueeze(-2) @ root).mT  # (..., H, n, 1): L^T d_t, 0 where unused
    whitened = torch.linalg.solve_triangular(factor, projected, upper=False)
    log_det = 2 * torch.log(torch.diagonal(factor, dim1=-2, dim2=-1)).sum(-1)
    values = torch.exp(-0.5 * log_det - 0.5 * (whitened.squeeze(-1) ** 2).sum(-1))
    return torch.where(failed, torch.zeros_like(values), values)


def _gains(problem, covs) -> torch.Tensor:
    """(C_t + P^-1)^-1 = L M_t^-1 L^T for each t: (..., H, n, n) (0 where M_t cannot be
    factorised, as the reward weight is 0 there)."""
    root, factor, failed = _whitened(problem, covs)
    gains = root @ torch.cholesky_solve(root.mT.expand_as(factor), factor)
    return torch.where(failed[..., None, None], torch.zeros_like(gains), gains)


def objective(problem, policy, params) -> torch.Tensor:
    """U(w) = sum_t E[R(z_t)]: params (..., d) -> (...)."""
    means, covs, _ = marginals(problem, policy, params)
    return expected_rewards(problem, means, covs).sum(-1)
