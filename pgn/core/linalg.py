"""Safeguarded solves with curvature matrices (paper-notes 5.1-5.2, 10).

Every preconditioner in pgn is used as x = A^-1 b with A expected symmetric positive definite:
A = G (natural gradient), -H2 or -D2 (approximate Newton) or -H (Newton). Sampling noise, a learned
variance, collinear features or the full Hessian break that. The safeguard, applied in the
eigenbasis of the symmetrised A = V diag(lambda) V^T, is

    lambda_i -> max(|lambda_i|, floor * max_j |lambda_j|)

i.e. negative curvature (below -floor * max |lambda|) is flipped, as in saddle-free Newton
(Dauphin et al. 2014), and near-null directions are floored relative to the largest eigenvalue.
For a well-conditioned positive definite A it changes nothing. An all-zero A leaves b unchanged
(x = b) and says so. The diagnostics count the eigenvalues flipped or floored: no silent
regularisation.
"""

from __future__ import annotations

import torch


class NonFiniteCurvature(ValueError):
    """The curvature or the gradient holds inf or NaN: no direction exists (float64 overflowed,
    e.g. a learned noise scale collapsing to 1e-80 makes H1' ~ sigma^-4 infinite)."""


def _report(eig: torch.Tensor, flipped: int, floored: int, degenerate: bool) -> dict:
    magnitude = eig.abs()
    smallest = magnitude.min().item()
    return {
        "eig_min": eig.min().item(),
        "eig_max": eig.max().item(),
        "condition": (magnitude.max().item() / smallest) if smallest > 0 else float("inf"),
        "flipped": flipped,
        "floored": floored,
        "degenerate": degenerate,
        "safeguarded": bool(flipped or floored or degenerate),
    }


def safeguarded_solve(
    matrix: torch.Tensor, rhs: torch.Tensor, floor: float
) -> tuple[torch.Tensor, dict]:
    """x = A^-1 b with the eigenvalue safeguard. A (d, d), b (d,) -> (x (d,), diagnostics)."""
    if matrix.shape != (rhs.shape[0], rhs.shape[0]):
        raise ValueError(f"safeguarded_solve: A {tuple(matrix.shape)} does not match b {rhs.shape}")
    if not torch.isfinite(matrix).all() or not torch.isfinite(rhs).all():
        raise NonFiniteCurvature(
            "safeguarded_solve: the curvature matrix or the gradient is not finite"
        )
    eig, vec = torch.linalg.eigh(0.5 * (matrix + matrix.T))
    scale = eig.abs().max()
    if scale == 0:
        return rhs.clone(), _report(eig, 0, 0, True)
    magnitude = eig.abs()
    lower = floor * scale
    clipped = torch.clamp(magnitude, min=lower)
    flipped = int((eig < -lower).sum())  # below the floor, the sign is round-off: floored
    floored = int((magnitude < lower).sum())
    return vec @ ((vec.T @ rhs) / clipped), _report(eig, flipped, floored, False)


def safeguarded_divide(
    diagonal: torch.Tensor, rhs: torch.Tensor, floor: float
) -> tuple[torch.Tensor, dict]:
    """x = diag(a)^-1 b, the same safeguard on the entries of a. a, b (d,) -> (x, diagnostics)."""
    if diagonal.shape != rhs.shape:
        raise ValueError(f"safeguarded_divide: a {diagonal.shape} does not match b {rhs.shape}")
    if not torch.isfinite(diagonal).all() or not torch.isfinite(rhs).all():
        raise NonFiniteCurvature(
            "safeguarded_divide: the curvature diagonal or the gradient is not finite"
        )
    scale = diagonal.abs().max()
    if scale == 0:
        return rhs.clone(), _report(diagonal, 0, 0, True)
    magnitude = diagonal.abs()
    lower = floor * scale
    flipped = int((diagonal < -lower).sum())
    floored = int((magnitude < lower).sum())
    return rhs / torch.clamp(magnitude, min=lower), _report(diagonal, flipped, floored, False)


def conjugate_gradient(
    product,
    b: torch.Tensor,
    *,
    tolerance: float = 1e-10,
    max_iterations: int | None = None,
    damping: float = 0.0,
    damping_scale: str = "relative",
    tolerance_scale: str = "relative",
    start: torch.Tensor | None = None,
) -> tuple[torch.Tensor, dict]:
    """x ~ A^-1 b by conjugate gradients on the products v -> A v (A symmetric, never formed;
    Nocedal & Wright 2006, alg. 5.2), for A expected positive definite: G, or -H2 for a
    neural policy, where it need not be. Safeguard (Steihaug 1983): at the first search
    direction p with p^T A p <= 0 the iteration stops and returns the iterate so far, or b
    itself if that is still 0; every iterate of CG on the positive definite part keeps b^T x >
    0, so the result is an ascent direction for b = grad U. Stops when |r| <= tolerance |b|
    (tolerance_scale "relative") or |r|^2 < tolerance ("absolute", sb3-contrib's residual_tol),
    or after max_iterations (default len(b)) products. Never NaN: a non-finite product raises
    NonFiniteCurvature. Damping (Tikhonov, as TRPO's cg_damping and Martens 2010's lambda, but
    damping_scale "relative", so that rescaling A leaves x's direction alone): CG runs on A +
    lambda I with lambda = damping x b^T A b / b^T b, A's curvature along b, read off the first
    product; "absolute": lambda = damping, as sb3-contrib's TRPO adds cg_damping x v to each
    product. start: the first iterate x_0 (default 0; absolute damping only, whose lambda is known
    before the first product), r_0 = b - (A + lambda I) x_0, as sb3-contrib's solver starts from
    1e-4 N(0, I). Diagnostics: cg_iterations, cg_residual (|r| / |b|, of the damped system),
    negative_curvature, safeguarded, damping_lambda."""
    _check_solve(b, damping_scale, tolerance_scale, start)
    limit = len(b) if max_iterations is None else max_iterations
    relative = damping_scale == "relative"
    lam = 0.0 if relative else damping
    x = torch.zeros_like(b) if start is None else start.clone()
    r = b.clone() if start is None else b - _finite(product(x)) - lam * x
    p, squared = r.clone(), (r @ r).item()
    scale = (b @ b).item() ** 0.5
    report = {"cg_iterations": 0, "cg_residual": 0.0, "negative_curvature": False}
    if scale == 0:
        return x, {**report, "safeguarded": False, "damping_lambda": lam}
    relative_stop = tolerance_scale == "relative"
    for iteration in range(limit):
        if (squared**0.5 <= tolerance * scale) if relative_stop else (squared < tolerance):
            break
        Ap = _finite(product(p))
        if iteration == 0 and relative:  # p = b: A's curvature along b sets the damping
            lam = max(damping * (p @ Ap).item() / squared, 0.0)
        Ap = Ap + lam * p
        curvature = (p @ Ap).item()
        if not curvature > 0:
            report["negative_curvature"] = True
            if iteration == 0:
                x = b.clone()
            break
        alpha = squared / curvature
        x, r = x + alpha * p, r - alpha * Ap
        following = (r @ r).item()
        p, squared = r + (following / squared) * p, following
        report["cg_iterations"] = iteration + 1
    report["cg_residual"] = squared**0.5 / scale
    return x, {**report, "safeguarded": report["negative_curvature"], "damping_lambda": lam}


SCALES = ("relative", "absolute")  # of the damping and of the tolerance


def _check_solve(b, damping_scale: str, tolerance_scale: str, start) -> None:
    if not torch.isfinite(b).all():
        raise NonFiniteCurvature("conjugate_gradient: the right-hand side is not finite")
    for name, value in (("damping_scale", damping_scale), ("tolerance_scale", tolerance_scale)):
        if value not in SCALES:
            raise ValueError(f"conjugate_gradient: {name} must be one of {SCALES}, got {value!r}")
    if start is not None and damping_scale != "absolute":
        raise ValueError("conjugate_gradient: a start needs damping_scale='absolute'")


def _finite(product: torch.Tensor) -> torch.Tensor:
    if not torch.isfinite(product).all():
        raise NonFiniteCurvature("conjugate_gradient: a curvature product is not finite")
    return product
