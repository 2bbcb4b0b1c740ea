"""The arm's exact statistics as one compiled pass per instance (numba): U, its gradient by a
hand-written adjoint, and the reward-weighted pair moments, for a batch of linear-Gaussian
problems. The same quantities as pgn.estimators.exact_gaussian's torch program (its test
oracle, to 1e-10), at a small fraction of the cost: the torch program's batched 9 x 9 Cholesky
factors and products are paid matrix by matrix, and its autograd graph op by op (BENCHMARKS.md).

Forward (t = 1..H; s_1 ~ N(0, S0)): L = A + B K, Q = sigma^2 B B^T + Sigma,
    S_{t+1} = L S_t L^T + Q,  mu_{t+1} = L mu_t + B m;  z_t = (s_t, K s_t + m + sigma eps) has
    mean (mu_t, K mu_t + m) and covariance C_t = [[S, S K^T], [K S, K S K^T + sigma^2 I]];
    with V_t = C_t + P^-1, d_t = z_t's mean - z*:  r_t = E[R(z_t)] = det(P V_t)^-1/2
    exp(-1/2 d_t^T V_t^-1 d_t),  U = sum_t r_t  (module docstring of exact_gaussian).
Adjoint: with G_t = V_t^-1 and u_t = -G_t d_t, dr_t/dmean_t = r_t u_t and dr_t/dC_t =
    r_t (u_t u_t^T - G_t) / 2; these flow back through the two recursions (a smoother's backward
    pass) into K, m and rho = log sigma.
Moments: exact_gaussian.reward_weighted_moments's backward recursion, from the same G_t, u_t.

Where V_t cannot be factorised (covariances overflowing under an unstable closed loop) r_t is
taken as 0 with no gradient, as in the torch program; the adjoint pass starts at the last t with
r_t > 0, so the gradient stays finite where the torch program's is 0 * inf.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy", fastmath={"contract", "reassoc"})
def _cholesky(V, out):
    """Lower Cholesky factor of V (n, n) into out; False if V is not positive definite (or not
    finite) in floating point."""
    n = V.shape[0]
    for j in range(n):
        total = V[j, j]
        for k in range(j):
            total -= out[j, k] * out[j, k]
        if not (total.real > 0.0) or not math.isfinite(total.real):
            return False
        pivot = np.sqrt(total)
        out[j, j] = pivot
        for i in range(j + 1, n):
            total = V[i, j]
            for k in range(j):
                total -= out[i, k] * out[j, k]
            out[i, j] = total / pivot
        for i in range(j):
            out[i, j] = 0.0
    return True


@njit(cache=True, error_model="numpy", fastmath={"contract", "reassoc"})
def _inverse_from_cholesky(factor, out):
    """V^-1 (n, n) from V's lower Cholesky factor: invert the factor, then (L^-1)^T L^-1."""
    n = factor.shape[0]
    inverse = np.zeros((n, n), dtype=factor.dtype)
    for j in range(n):
        inverse[j, j] = 1.0 / factor[j, j]
        for i in range(j + 1, n):
            total = 0.0
            for k in range(j, i):
                total -= factor[i, k] * inverse[k, j]
            inverse[i, j] = total / factor[i, i]
    for i in range(n):
        for j in range(i + 1):
            total = 0.0
            for k in range(i, n):
                total += inverse[k, i] * inverse[k, j]
            out[i, j] = total
            out[j, i] = total


@njit(cache=True, error_model="numpy", fastmath={"contract", "reassoc"})
def _mul(X, Y, out, scale, accumulate):
    """out (+)= scale X Y (X^T Y and X Y^T by passing the transposed views). The kernel's small
    products are plain loops: a BLAS call per 9 x 9 product costs more than its arithmetic."""
    for i in range(X.shape[0]):
        for j in range(Y.shape[1]):
            total = 0.0
            for k in range(X.shape[1]):
                total += X[i, k] * Y[k, j]
            out[i, j] = out[i, j] + scale * total if accumulate else scale * total


@njit(cache=True, error_model="numpy", fastmath={"contract", "reassoc"})
def _mv(X, v, out, scale, accumulate, transpose):
    """out (+)= scale op(X) v, op = transpose or not."""
    rows = X.shape[1] if transpose else X.shape[0]
    inner = X.shape[0] if transpose else X.shape[1]
    for i in range(rows):
        total = 0.0
        for k in range(inner):
            total += (X[k, i] if transpose else X[i, k]) * v[k]
        out[i] = out[i] + scale * total if accumulate else scale * total


@njit(cache=True, error_model="numpy", fastmath={"contract", "reassoc"})
def _instance(A, B, S0, Sigma, target, covariance, log_det_p, H, K, m, variance, want):
    """One instance (module docstring). want: 0 U and the state moments, 1 with the gradient, 2
    with the reward-weighted pair moments too. Returns (U, gradient (d,), weight, first (n_z,),
    second (n_z, n_z), state_mean (n_s,), state_second (n_s, n_s), largest |C_t| entry)."""
    ns, na = B.shape
    nz = ns + na
    dtype = K.dtype  # float64, or complex128 for complex-step Hessians
    L = A + np.zeros((ns, ns), dtype=dtype)
    _mul(B, K, L, 1.0, True)  # A + B K
    BBt = np.empty((ns, ns), dtype=dtype)
    _mul(B, B.T, BBt, 1.0, False)
    Q = variance * BBt + Sigma
    Bm = np.empty(ns, dtype=dtype)
    _mv(B, m, Bm, 1.0, False, False)
    S = np.empty((H, ns, ns), dtype=dtype)
    LS = np.empty((H, ns, ns), dtype=dtype)  # L S_t, for the adjoint
    mu = np.empty((H, ns), dtype=dtype)
    r = np.zeros(H, dtype=dtype)
    u = np.zeros((H, nz), dtype=dtype)
    G = np.zeros((H, nz, nz), dtype=dtype)
    C = np.empty((H, nz, nz), dtype=dtype)
    mean = np.empty((H, nz), dtype=dtype)
    V = np.empty((nz, nz), dtype=dtype)
    factor = np.empty((nz, nz), dtype=dtype)
    gap = np.empty(nz, dtype=dtype)
    KS = np.empty((na, ns), dtype=dtype)
    state_mean, state_second = np.zeros(ns, dtype=dtype), np.zeros((ns, ns), dtype=dtype)
    S[0] = S0
    mu[0] = 0.0
    largest = 0.0
    U = variance * 0.0
    last = -1  # the last t with r_t > 0: after it every adjoint is 0
    for t in range(H):
        St, mt, Ct = S[t], mu[t], C[t]
        for i in range(ns):
            state_mean[i] += mt[i]
            for j in range(ns):
                state_second[i, j] += St[i, j] + mt[i] * mt[j]
        _mul(K, St, KS, 1.0, False)
        Ct[:ns, :ns] = St
        Ct[ns:, :ns] = KS
        Ct[:ns, ns:] = KS.T
        _mul(KS, K.T, Ct[ns:, ns:], 1.0, False)
        for i in range(na):
            Ct[ns + i, ns + i] += variance
        mean[t, :ns] = mt
        _mv(K, mt, mean[t, ns:], 1.0, False, False)
        mean[t, ns:] += m
        for i in range(nz):
            for j in range(nz):
                V[i, j] = Ct[i, j] + covariance[i, j]
                largest = max(largest, abs(Ct[i, j].real))
        if _cholesky(V, factor):
            log_det = log_det_p
            for i in range(nz):
                log_det += 2.0 * np.log(factor[i, i])
            squared = 0.0
            for i in range(nz):  # forward substitution: factor^-1 d
                total = mean[t, i] - target[i]
                for k in range(i):
                    total -= factor[i, k] * gap[k]
                gap[i] = total / factor[i, i]
                squared += gap[i] * gap[i]
            r[t] = np.exp(-0.5 * log_det - 0.5 * squared)
            U += r[t]
            if r[t].real > 0:
                last = t
            if want > 0:
                _inverse_from_cholesky(factor, G[t])
                _mv(G[t], target - mean[t], u[t], 1.0, False, False)
        _mul(L, St, LS[t], 1.0, False)
        if t + 1 < H:
            _mul(LS[t], L.T, S[t + 1], 1.0, False)
            S[t + 1] += Q
            _mv(L, mt, mu[t + 1], 1.0, False, False)
            mu[t + 1] += Bm
    d = na * ns + na + 1
    gradient = np.zeros(d, dtype=dtype)
    weight, first, second = U * 0.0, np.zeros(nz, dtype=dtype), np.zeros((nz, nz), dtype=dtype)
    if want == 0:
        return U, gradient, weight, first, second, state_mean, state_second, largest
    # the adjoint pass: S_bar, mu_bar are the adjoints of S_{t+1}, mu_{t+1}
    S_bar, mu_bar, S_new, mu_new = (
        np.zeros((ns, ns), dtype=dtype),
        np.zeros(ns, dtype=dtype),
        np.empty((ns, ns), dtype=dtype),
        np.empty(ns, dtype=dtype),
    )
    K_bar, m_bar, L_bar = (
        np.zeros((na, ns), dtype=dtype),
        np.zeros(na, dtype=dtype),
        np.zeros((ns, ns), dtype=dtype),
    )
    C_bar, z_bar = np.empty((nz, nz), dtype=dtype), np.empty(nz, dtype=dtype)
    lifted, SL = np.empty((nz, ns), dtype=dtype), np.empty((ns, ns), dtype=dtype)
    variance_bar = U * 0.0
    # from `last` on the adjoints vanish; starting there also keeps 0 * inf (covariances that
    # overflowed under an unstable loop, where r_t = 0) out of the gradient
    for t in range(last, -1, -1):
        St, mt = S[t], mu[t]
        for i in range(nz):
            z_bar[i] = r[t] * u[t, i]
            for j in range(nz):
                C_bar[i, j] = 0.5 * r[t] * (u[t, i] * u[t, j] - G[t, i, j])
        # through S_{t+1} = L S_t L^T + Q and mu_{t+1} = L mu_t + B m
        _mul(S_bar, LS[t], L_bar, 2.0, True)
        for i in range(ns):
            for j in range(ns):
                L_bar[i, j] += mu_bar[i] * mt[j]
                variance_bar += S_bar[i, j] * BBt[i, j]
        _mv(B, mu_bar, m_bar, 1.0, True, True)
        # through C_t = lift S_t lift^T + sigma^2 E_a (lift = [I; K]) and z_t's mean
        lifted[:, :] = C_bar[:, :ns]
        _mul(C_bar[:, ns:], K, lifted, 1.0, True)  # C_bar lift
        _mul(lifted[ns:], St, K_bar, 2.0, True)
        for i in range(na):
            m_bar[i] += z_bar[ns + i]
            variance_bar += C_bar[ns + i, ns + i]
            for j in range(ns):
                K_bar[i, j] += z_bar[ns + i] * mt[j]
        _mul(S_bar, L, SL, 1.0, False)
        _mul(L.T, SL, S_new, 1.0, False)
        S_new += lifted[:ns]
        _mul(K.T, lifted[ns:], S_new, 1.0, True)
        _mv(L, mu_bar, mu_new, 1.0, False, True)
        mu_new += z_bar[:ns]
        _mv(K, z_bar[ns:], mu_new, 1.0, True, True)
        S_bar, S_new = S_new, S_bar
        mu_bar, mu_new = mu_new, mu_bar
    _mul(B.T, L_bar, K_bar, 1.0, True)
    gradient[: na * ns] = K_bar.ravel()
    gradient[na * ns : na * ns + na] = m_bar
    gradient[-1] = 2.0 * variance * variance_bar
    if want == 1:
        return U, gradient, weight, first, second, state_mean, state_second, largest
    # the reward-weighted moments (exact_gaussian.reward_weighted_moments): b, D over tau = H..1
    F = np.empty((nz, nz), dtype=dtype)
    F[:ns, :ns], F[:ns, ns:] = A, B
    _mul(K, F[:ns], F[ns:], 1.0, False)
    b, D, total = np.zeros(nz, dtype=dtype), np.zeros((nz, nz), dtype=dtype), U * 0.0
    b_new, D_new, DF, shift = (
        np.empty(nz, dtype=dtype),
        np.empty((nz, nz), dtype=dtype),
        np.empty((nz, nz), dtype=dtype),
        np.empty(nz, dtype=dtype),
    )
    for t in range(H - 1, -1, -1):
        Ct, mt = C[t], mean[t]
        _mv(F, b, b_new, 1.0, False, True)
        _mul(D, F, DF, 1.0, False)
        _mul(F.T, DF, D_new, 1.0, False)
        for i in range(nz):
            b_new[i] += r[t] * u[t, i]
            for j in range(nz):
                D_new[i, j] += r[t] * (u[t, i] * u[t, j] - G[t, i, j])
        b, b_new = b_new, b
        D, D_new = D_new, D
        total += r[t]
        if total.real > 0:
            _mv(Ct, b, shift, 1.0, False, False)
            _mul(D, Ct, DF, 1.0, False)
            _mul(Ct, DF, second, 1.0, True)
            weight += total
            for i in range(nz):
                first[i] += total * mt[i] + shift[i]
                for j in range(nz):
                    second[i, j] += total * (Ct[i, j] + mt[i] * mt[j])
                    second[i, j] += mt[i] * shift[j] + shift[i] * mt[j]
    return U, gradient, weight, first, second, state_mean, state_second, largest


@njit(cache=True, error_model="numpy", fastmath={"contract", "reassoc"})
def exact_batch(A, B, S0, Sigma, target, covariance, log_det_p, H, params, want):
    """Every instance of a batch: problem arrays with a leading batch dimension (n,) (A (n, n_s,
    n_s), B (n, n_s, n_a), S0 and Sigma (n, n_s, n_s), target (n, n_z), covariance = P^-1 (n,
    n_z, n_z), log_det_p = log det P (n,)), params (n, d). Returns U (n,), gradient (n, d),
    weight (n,), first (n, n_z), second (n, n_z, n_z), state_mean (n, n_s), state_second (n,
    n_s, n_s), largest (n,); want as in _instance."""
    n, d = params.shape
    dtype = params.dtype
    ns, na = B.shape[1], B.shape[2]
    nz = ns + na
    U, gradient, weight = (
        np.empty(n, dtype=dtype),
        np.empty((n, d), dtype=dtype),
        np.empty(n, dtype=dtype),
    )
    first, second = np.empty((n, nz), dtype=dtype), np.empty((n, nz, nz), dtype=dtype)
    state_mean, state_second = np.empty((n, ns), dtype=dtype), np.empty((n, ns, ns), dtype=dtype)
    largest = np.empty(n)
    for i in range(n):
        K = params[i, : na * ns].copy().reshape(na, ns)
        m = params[i, na * ns : na * ns + na].copy()
        variance = np.exp(2.0 * params[i, -1])
        out = _instance(
            A[i], B[i], S0[i], Sigma[i], target[i], covariance[i], log_det_p[i], H, K, m,
            variance, want,
        )  # fmt: skip
        U[i], gradient[i], weight[i], first[i], second[i] = out[0], out[1], out[2], out[3], out[4]
        state_mean[i], state_second[i], largest[i] = out[5], out[6], out[7]
    return U, gradient, weight, first, second, state_mean, state_second, largest
