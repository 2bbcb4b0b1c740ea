"""The arm's exact statistics as one compiled pass (numba): U, its gradient by a hand-written
adjoint, and the reward-weighted pair moments, for a batch of linear-Gaussian problems. The same
quantities as pgn.estimators.exact_gaussian's torch program (its test oracle, to 1e-10), at a
small fraction of the cost (BENCHMARKS.md).

Forward (t = 1..H; s_1 ~ N(0, S0)): L = A + B K, Q = sigma^2 B B^T + Sigma,
    S_{t+1} = L S_t L^T + Q,  mu_{t+1} = L mu_t + B m;  z_t = (s_t, K s_t + m + sigma eps) has
    mean (mu_t, K mu_t + m) and covariance C_t = [[S, S K^T], [K S, K S K^T + sigma^2 I]];
    with V_t = C_t + P^-1, d_t = z_t's mean - z*:  r_t = E[R(z_t)] = det(P V_t)^-1/2
    exp(-1/2 d_t^T V_t^-1 d_t),  U = sum_t r_t  (module docstring of exact_gaussian).
Adjoint: with G_t = V_t^-1 and u_t = -G_t d_t, dr_t/dmean_t = r_t u_t and dr_t/dC_t =
    r_t (u_t u_t^T - G_t) / 2; these flow back through the two recursions (a smoother's backward
    pass) into K, m and rho = log sigma.
Moments: exact_gaussian.reward_weighted_moments's backward recursion, from the same G_t, u_t.

Layout: instances go through in chunks of WIDTH lanes, the innermost axis of every array, so
each small matrix operation is one loop nest for WIDTH instances: loop overhead and allocations
are paid once per chunk, not once per instance (in batches, U with its gradient 2.0x faster than
the instance-by-instance pass this replaced; a lone instance, padded to a chunk, 1.9x slower;
WIDTH's comment). The compiler does not turn the lane loops into SIMD instructions (numba runs
LLVM without its SLP vectoriser, and cannot prove that the arrays do not alias): that factor is
still to be had. A lane's arithmetic does not depend on its chunk or its neighbours, so an
instance gives the same bits alone as in any batch (a short last chunk is padded with copies of
its first row).

Where V_t cannot be factorised, or its inverse overflows (covariances overflowing under an
unstable closed loop), r_t is taken as 0 with no gradient, as in the torch program. After a
lane's last r_t > 0 its forward values are set to 0 before the backward passes, whose terms
there are then exact zeros: the gradient stays finite where the torch program's is 0 * inf.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Lanes per chunk, a compile-time constant: the width that the measured costs chose
# (docs/design.md, "The arm's compiled pass")
WIDTH = 4
_FLAGS = {"cache": True, "error_model": "numpy", "fastmath": {"contract"}}


@njit(**_FLAGS)
def _mul(X, Y, out, scale, accumulate, tx, ty):
    """out (+)= scale op(X) op(Y) lane by lane: op(X) (a, b), op(Y) (b, c), out (a, c, WIDTH);
    tx (ty): X (Y) is stored transposed."""
    rows = X.shape[1] if tx else X.shape[0]
    inner = X.shape[0] if tx else X.shape[1]
    columns = Y.shape[0] if ty else Y.shape[1]
    for i in range(rows):
        for j in range(columns):
            if not accumulate:
                for lane in range(WIDTH):
                    out[i, j, lane] = 0.0
            for k in range(inner):
                xr, xc = (k, i) if tx else (i, k)
                yr, yc = (j, k) if ty else (k, j)
                for lane in range(WIDTH):
                    out[i, j, lane] += scale * X[xr, xc, lane] * Y[yr, yc, lane]


@njit(**_FLAGS)
def _mv(X, v, out, accumulate, transpose):
    """out (+)= op(X) v lane by lane: op(X) (a, b), v (b, WIDTH), out (a, WIDTH)."""
    rows = X.shape[1] if transpose else X.shape[0]
    inner = X.shape[0] if transpose else X.shape[1]
    for i in range(rows):
        if not accumulate:
            for lane in range(WIDTH):
                out[i, lane] = 0.0
        for k in range(inner):
            xr, xc = (k, i) if transpose else (i, k)
            for lane in range(WIDTH):
                out[i, lane] += X[xr, xc, lane] * v[k, lane]


@njit(**_FLAGS)
def _cholesky(V, out, ok):
    """Lower Cholesky factors of V (n, n, WIDTH) into out's lower triangle; ok[lane] False where
    V is not positive definite or not finite in floating point (that lane's factor is then
    meaningless; its pivots are replaced by 1 so the other lanes carry on)."""
    n = V.shape[0]
    for lane in range(WIDTH):
        ok[lane] = True
    for j in range(n):
        for lane in range(WIDTH):
            out[j, j, lane] = V[j, j, lane]
        for k in range(j):
            for lane in range(WIDTH):
                out[j, j, lane] -= out[j, k, lane] * out[j, k, lane]
        for lane in range(WIDTH):
            pivot = out[j, j, lane]
            good = pivot.real > 0.0 and pivot.real < np.inf
            ok[lane] = ok[lane] and good
            out[j, j, lane] = np.sqrt(pivot) if good else 1.0
        for i in range(j + 1, n):
            for lane in range(WIDTH):
                out[i, j, lane] = V[i, j, lane]
            for k in range(j):
                for lane in range(WIDTH):
                    out[i, j, lane] -= out[i, k, lane] * out[j, k, lane]
            for lane in range(WIDTH):
                out[i, j, lane] /= out[j, j, lane]


@njit(**_FLAGS)
def _inverse_from_cholesky(factor, inverse, out):
    """V^-1 (n, n, WIDTH) into out from V's lower Cholesky factors: the factor's inverse (into
    `inverse`, lower triangle), then (L^-1)^T L^-1."""
    n = factor.shape[0]
    for j in range(n):
        for lane in range(WIDTH):
            inverse[j, j, lane] = 1.0 / factor[j, j, lane]
        for i in range(j + 1, n):
            for lane in range(WIDTH):
                inverse[i, j, lane] = 0.0
            for k in range(j, i):
                for lane in range(WIDTH):
                    inverse[i, j, lane] -= factor[i, k, lane] * inverse[k, j, lane]
            for lane in range(WIDTH):
                inverse[i, j, lane] /= factor[i, i, lane]
    for i in range(n):
        for j in range(i + 1):
            for lane in range(WIDTH):
                out[i, j, lane] = 0.0
            for k in range(i, n):
                for lane in range(WIDTH):
                    out[i, j, lane] += inverse[k, i, lane] * inverse[k, j, lane]
            for lane in range(WIDTH):
                out[j, i, lane] = out[i, j, lane]


@njit(**_FLAGS)
def _chunk(A, B, S0, Sigma, target, covariance, log_det_p, H, K, m, variance, want, out):
    """WIDTH instances (module docstring), every array with the lanes last: A (n_s, n_s, W), B
    (n_s, n_a, W), S0 and Sigma (n_s, n_s, W), target (n_z, W), covariance = P^-1 (n_z, n_z,
    W), log_det_p (W,), K (n_a, n_s, W), m (n_a, W), variance (W,). want: 0 U and the state
    moments, 1 with the gradient, 2 with the reward-weighted pair moments too. Writes into out =
    (U (W,), gradient (d, W), weight (W,), first (n_z, W), second (n_z, n_z, W), state_mean
    (n_s, W), state_second (n_s, n_s, W), largest |C_t| entry (W,))."""
    U, gradient, weight, first, second, state_mean, state_second, largest = out
    ns, na = B.shape[0], B.shape[1]
    nz = ns + na
    dtype = K.dtype  # float64, or complex128 for complex-step Hessians
    W = WIDTH
    L = np.empty((ns, ns, W), dtype=dtype)
    _mul(B, K, L, 1.0, False, False, False)
    BBt = np.empty((ns, ns, W), dtype=dtype)
    _mul(B, B, BBt, 1.0, False, False, True)
    Q = np.empty((ns, ns, W), dtype=dtype)
    for i in range(ns):
        for j in range(ns):
            for lane in range(W):
                L[i, j, lane] += A[i, j, lane]
                Q[i, j, lane] = variance[lane] * BBt[i, j, lane] + Sigma[i, j, lane]
    Bm = np.empty((ns, W), dtype=dtype)
    _mv(B, m, Bm, False, False)
    S, LS = np.empty((H, ns, ns, W), dtype=dtype), np.empty((H, ns, ns, W), dtype=dtype)
    mu, r = np.empty((H, ns, W), dtype=dtype), np.empty((H, W), dtype=dtype)
    u, G = np.empty((H, nz, W), dtype=dtype), np.empty((H, nz, nz, W), dtype=dtype)
    C, mean = np.empty((H, nz, nz, W), dtype=dtype), np.empty((H, nz, W), dtype=dtype)
    V, factor = np.empty((nz, nz, W), dtype=dtype), np.empty((nz, nz, W), dtype=dtype)
    inverse, gap = np.empty((nz, nz, W), dtype=dtype), np.empty((nz, W), dtype=dtype)
    KS, KSK = np.empty((na, ns, W), dtype=dtype), np.empty((na, na, W), dtype=dtype)
    ok, value = np.empty(W, dtype=np.bool_), np.empty(W, dtype=dtype)
    last = np.full(W, -1)  # each lane's last t with r_t > 0: after it every adjoint is 0
    for lane in range(W):
        U[lane], largest[lane] = 0.0, 0.0
        for i in range(ns):
            mu[0, i, lane], state_mean[i, lane] = 0.0, 0.0
            for j in range(ns):
                S[0, i, j, lane], state_second[i, j, lane] = S0[i, j, lane], 0.0
    for t in range(H):
        St, mt, Ct, zt = S[t], mu[t], C[t], mean[t]
        _mul(K, St, KS, 1.0, False, False, False)
        _mul(KS, K, KSK, 1.0, False, False, True)
        for i in range(ns):
            for lane in range(W):
                state_mean[i, lane] += mt[i, lane]
                zt[i, lane] = mt[i, lane]
            for j in range(ns):
                for lane in range(W):
                    state_second[i, j, lane] += St[i, j, lane] + mt[i, lane] * mt[j, lane]
                    Ct[i, j, lane] = St[i, j, lane]
        for a in range(na):
            for j in range(ns):
                for lane in range(W):
                    Ct[ns + a, j, lane] = KS[a, j, lane]
                    Ct[j, ns + a, lane] = KS[a, j, lane]
            for b in range(na):
                for lane in range(W):
                    Ct[ns + a, ns + b, lane] = KSK[a, b, lane]
            for lane in range(W):
                Ct[ns + a, ns + a, lane] += variance[lane]
        _mv(K, mt, zt[ns:], False, False)
        for i in range(nz):
            for lane in range(W):
                if i >= ns:
                    zt[i, lane] += m[i - ns, lane]
                gap[i, lane] = zt[i, lane] - target[i, lane]
            for j in range(nz):
                for lane in range(W):
                    V[i, j, lane] = Ct[i, j, lane] + covariance[i, j, lane]
                    largest[lane] = max(largest[lane], abs(Ct[i, j, lane].real))
        _cholesky(V, factor, ok)
        for i in range(nz):  # forward substitution: gap <- factor^-1 d
            for k in range(i):
                for lane in range(W):
                    gap[i, lane] -= factor[i, k, lane] * gap[k, lane]
            for lane in range(W):
                gap[i, lane] /= factor[i, i, lane]
        for lane in range(W):
            log_det, squared = np.log(factor[0, 0, lane]), gap[0, lane] * gap[0, lane]
            for i in range(1, nz):  # a sum of logs: the product overflows under unstable loops
                log_det += np.log(factor[i, i, lane])
                squared += gap[i, lane] * gap[i, lane]
            value[lane] = np.exp(-0.5 * log_det_p[lane] - log_det - 0.5 * squared)
        # G_t and u_t at every want, so that which r_t count (below) never depends on want
        _inverse_from_cholesky(factor, inverse, G[t])
        for i in range(nz):
            for lane in range(W):
                gap[i, lane] = target[i, lane] - zt[i, lane]
        _mv(G[t], gap, u[t], False, False)
        for lane in range(W):
            # a factor whose inverse overflows (pivots lost to cancellation among covariances
            # ~1e127) counts as no factor: r_t = 0, with no gradient
            for i in range(nz):
                ok[lane] = ok[lane] and abs(u[t, i, lane]) < np.inf
                for j in range(nz):
                    ok[lane] = ok[lane] and abs(G[t, i, j, lane]) < np.inf
            r[t, lane] = value[lane] if ok[lane] else 0.0
            U[lane] += r[t, lane]
            if r[t, lane].real > 0:
                last[lane] = t
            if not ok[lane]:
                for i in range(nz):
                    u[t, i, lane] = 0.0
                    for j in range(nz):
                        G[t, i, j, lane] = 0.0
        _mul(L, St, LS[t], 1.0, False, False, False)
        if t + 1 < H:
            _mul(LS[t], L, S[t + 1], 1.0, False, False, True)
            _mv(L, mt, mu[t + 1], False, False)
            for i in range(ns):
                for lane in range(W):
                    mu[t + 1, i, lane] += Bm[i, lane]
                for j in range(ns):
                    for lane in range(W):
                        S[t + 1, i, j, lane] += Q[i, j, lane]
    if want == 0:
        return
    for t in range(H):  # past its last reward a lane's forward values only meet zero adjoints
        for lane in range(W):
            if t > last[lane]:
                _zero_lane(S[t], lane)
                _zero_lane(LS[t], lane)
                _zero_lane(C[t], lane)
                _zero_lane(G[t], lane)
                for i in range(nz):
                    mean[t, i, lane], u[t, i, lane] = 0.0, 0.0
                    if i < ns:
                        mu[t, i, lane] = 0.0
    start = last.max()
    _adjoint(L, B, BBt, K, S, LS, mu, r, u, G, variance, start, gradient)
    if want == 2:
        _pair_moments(A, B, K, C, mean, r, u, G, start, weight, first, second)


@njit(**_FLAGS)
def _zero_lane(X, lane):
    """X[:, :, lane] = 0."""
    for i in range(X.shape[0]):
        for j in range(X.shape[1]):
            X[i, j, lane] = 0.0


@njit(**_FLAGS)
def _adjoint(L, B, BBt, K, S, LS, mu, r, u, G, variance, start, gradient):
    """The gradient (d, W) of U by the backward pass over t = start..1 (module docstring); S_bar,
    mu_bar are the adjoints of S_{t+1}, mu_{t+1}."""
    ns, na, W = B.shape[0], B.shape[1], WIDTH
    nz = ns + na
    dtype = K.dtype
    S_bar, S_new = np.zeros((ns, ns, W), dtype=dtype), np.empty((ns, ns, W), dtype=dtype)
    mu_bar, mu_new = np.zeros((ns, W), dtype=dtype), np.empty((ns, W), dtype=dtype)
    K_bar, m_bar = np.zeros((na, ns, W), dtype=dtype), np.zeros((na, W), dtype=dtype)
    L_bar, SL = np.zeros((ns, ns, W), dtype=dtype), np.empty((ns, ns, W), dtype=dtype)
    C_bar, z_bar = np.empty((nz, nz, W), dtype=dtype), np.empty((nz, W), dtype=dtype)
    lifted = np.empty((nz, ns, W), dtype=dtype)
    variance_bar = np.zeros(W, dtype=dtype)
    for t in range(start, -1, -1):
        St, mt = S[t], mu[t]
        for i in range(nz):
            for lane in range(W):
                z_bar[i, lane] = r[t, lane] * u[t, i, lane]
            for j in range(nz):
                for lane in range(W):
                    C_bar[i, j, lane] = (
                        0.5 * r[t, lane] * (u[t, i, lane] * u[t, j, lane] - G[t, i, j, lane])
                    )
        # through S_{t+1} = L S_t L^T + Q and mu_{t+1} = L mu_t + B m
        _mul(S_bar, LS[t], L_bar, 2.0, True, False, False)
        for i in range(ns):
            for j in range(ns):
                for lane in range(W):
                    L_bar[i, j, lane] += mu_bar[i, lane] * mt[j, lane]
                    variance_bar[lane] += S_bar[i, j, lane] * BBt[i, j, lane]
        _mv(B, mu_bar, m_bar, True, True)
        # through C_t = lift S_t lift^T + sigma^2 E_a (lift = [I; K]) and z_t's mean
        for i in range(nz):
            for j in range(ns):
                for lane in range(W):
                    lifted[i, j, lane] = C_bar[i, j, lane]
                for a in range(na):
                    for lane in range(W):
                        lifted[i, j, lane] += C_bar[i, ns + a, lane] * K[a, j, lane]
        _mul(lifted[ns:], St, K_bar, 2.0, True, False, False)
        for a in range(na):
            for lane in range(W):
                m_bar[a, lane] += z_bar[ns + a, lane]
                variance_bar[lane] += C_bar[ns + a, ns + a, lane]
            for j in range(ns):
                for lane in range(W):
                    K_bar[a, j, lane] += z_bar[ns + a, lane] * mt[j, lane]
        _mul(S_bar, L, SL, 1.0, False, False, False)
        _mul(L, SL, S_new, 1.0, False, True, False)
        for i in range(ns):
            for j in range(ns):
                for lane in range(W):
                    S_new[i, j, lane] += lifted[i, j, lane]
        _mul(K, lifted[ns:], S_new, 1.0, True, True, False)
        _mv(L, mu_bar, mu_new, False, True)
        for i in range(ns):
            for lane in range(W):
                mu_new[i, lane] += z_bar[i, lane]
        _mv(K, z_bar[ns:], mu_new, True, True)
        S_bar, S_new = S_new, S_bar
        mu_bar, mu_new = mu_new, mu_bar
    _mul(B, L_bar, K_bar, 1.0, True, True, False)
    for a in range(na):
        for lane in range(W):
            gradient[na * ns + a, lane] = m_bar[a, lane]
        for j in range(ns):
            for lane in range(W):
                gradient[a * ns + j, lane] = K_bar[a, j, lane]
    for lane in range(W):
        gradient[na * ns + na, lane] = 2.0 * variance[lane] * variance_bar[lane]


@njit(**_FLAGS)
def _pair_moments(A, B, K, C, mean, r, u, G, start, weight, first, second):
    """The reward-weighted pair moments (exact_gaussian.reward_weighted_moments): b, D over
    tau = start..1, into weight (W,), first (n_z, W), second (n_z, n_z, W)."""
    ns, na, W = B.shape[0], B.shape[1], WIDTH
    nz = ns + na
    dtype = K.dtype
    F = np.empty((nz, nz, W), dtype=dtype)
    for i in range(ns):
        for j in range(nz):
            for lane in range(W):
                F[i, j, lane] = A[i, j, lane] if j < ns else B[i, j - ns, lane]
    _mul(K, F[:ns], F[ns:], 1.0, False, False, False)
    b, D, total = (
        np.zeros((nz, W), dtype=dtype),
        np.zeros((nz, nz, W), dtype=dtype),
        np.zeros(W, dtype=dtype),
    )
    b_new, D_new = np.empty((nz, W), dtype=dtype), np.empty((nz, nz, W), dtype=dtype)
    DF, shift = np.empty((nz, nz, W), dtype=dtype), np.empty((nz, W), dtype=dtype)
    for lane in range(W):
        weight[lane] = 0.0
        for i in range(nz):
            first[i, lane] = 0.0
            for j in range(nz):
                second[i, j, lane] = 0.0
    for t in range(start, -1, -1):
        Ct, mt = C[t], mean[t]
        _mv(F, b, b_new, False, True)
        _mul(D, F, DF, 1.0, False, False, False)
        _mul(F, DF, D_new, 1.0, False, True, False)
        for i in range(nz):
            for lane in range(W):
                b_new[i, lane] += r[t, lane] * u[t, i, lane]
            for j in range(nz):
                for lane in range(W):
                    D_new[i, j, lane] += r[t, lane] * (
                        u[t, i, lane] * u[t, j, lane] - G[t, i, j, lane]
                    )
        b, b_new = b_new, b
        D, D_new = D_new, D
        _mv(Ct, b, shift, False, False)
        _mul(D, Ct, DF, 1.0, False, False, False)
        _mul(Ct, DF, second, 1.0, True, False, False)
        for lane in range(W):
            total[lane] += r[t, lane]
            weight[lane] += total[lane]
        for i in range(nz):
            for lane in range(W):
                first[i, lane] += total[lane] * mt[i, lane] + shift[i, lane]
            for j in range(nz):
                for lane in range(W):
                    second[i, j, lane] += total[lane] * (Ct[i, j, lane] + mt[i, lane] * mt[j, lane])
                    second[i, j, lane] += (
                        mt[i, lane] * shift[j, lane] + shift[i, lane] * mt[j, lane]
                    )


@njit(**_FLAGS)
def _lanes(x, rows):
    """x (n, ...) at the given rows (WIDTH,) -> (prod(...), WIDTH), the lanes last."""
    flat = x.reshape(x.shape[0], -1)
    out = np.empty((flat.shape[1], WIDTH), dtype=x.dtype)
    for lane in range(WIDTH):
        for k in range(flat.shape[1]):
            out[k, lane] = flat[rows[lane], k]
    return out


@njit(**_FLAGS)
def exact_batch(A, B, S0, Sigma, target, covariance, log_det_p, H, params, want):
    """Every instance of a batch: problem arrays with a leading batch dimension (n,) (A (n, n_s,
    n_s), B (n, n_s, n_a), S0 and Sigma (n, n_s, n_s), target (n, n_z), covariance = P^-1 (n,
    n_z, n_z), log_det_p = log det P (n,)), params (n, d), float64 or complex128. Returns U (n,),
    gradient (n, d), weight (n,), first (n, n_z), second (n, n_z, n_z), state_mean (n, n_s),
    state_second (n, n_s, n_s), largest (n,); want as in _chunk (the fields it does not ask for
    are 0)."""
    n, d = params.shape
    dtype = params.dtype
    ns, na = B.shape[1], B.shape[2]
    nz = ns + na
    W = WIDTH
    U, gradient, weight = (
        np.zeros(n, dtype=dtype),
        np.zeros((n, d), dtype=dtype),
        np.zeros(n, dtype=dtype),
    )
    first, second = np.zeros((n, nz), dtype=dtype), np.zeros((n, nz, nz), dtype=dtype)
    state_mean, state_second = np.empty((n, ns), dtype=dtype), np.empty((n, ns, ns), dtype=dtype)
    largest = np.empty(n)
    out = (
        np.empty(W, dtype=dtype),
        np.zeros((d, W), dtype=dtype),
        np.zeros(W, dtype=dtype),
        np.zeros((nz, W), dtype=dtype),
        np.zeros((nz, nz, W), dtype=dtype),
        np.empty((ns, W), dtype=dtype),
        np.empty((ns, ns, W), dtype=dtype),
        np.empty(W),
    )
    rows = np.empty(W, dtype=np.int64)
    for start in range(0, n, W):
        for lane in range(W):  # a short last chunk repeats its first row
            rows[lane] = start + lane if start + lane < n else start
        theta = _lanes(params, rows)
        variance = np.empty(W, dtype=dtype)
        for lane in range(W):
            variance[lane] = np.exp(2.0 * theta[d - 1, lane])
        _chunk(
            _lanes(A, rows).reshape(ns, ns, W),
            _lanes(B, rows).reshape(ns, na, W),
            _lanes(S0, rows).reshape(ns, ns, W),
            _lanes(Sigma, rows).reshape(ns, ns, W),
            _lanes(target, rows),
            _lanes(covariance, rows).reshape(nz, nz, W),
            _lanes(log_det_p, rows)[0],
            H,
            theta[: na * ns].copy().reshape(na, ns, W),
            theta[na * ns : na * ns + na].copy(),
            variance,
            want,
            out,
        )
        for lane in range(min(W, n - start)):
            i = start + lane
            U[i], largest[i] = out[0][lane], out[7][lane]
            for k in range(ns):
                state_mean[i, k] = out[5][k, lane]
                for j in range(ns):
                    state_second[i, k, j] = out[6][k, j, lane]
            if want > 0:
                for k in range(d):
                    gradient[i, k] = out[1][k, lane]
            if want == 2:
                weight[i] = out[2][lane]
                for k in range(nz):
                    first[i, k] = out[3][k, lane]
                    for j in range(nz):
                        second[i, k, j] = out[4][k, j, lane]
    return U, gradient, weight, first, second, state_mean, state_second, largest
