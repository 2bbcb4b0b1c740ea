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
) -> tuple[torch.Tensor, dict]:
    """x ~ A^-1 b by conjugate gradients on the products v -> A v (A symmetric, never formed;
    Nocedal & Wright 2006, alg. 5.2), for A expected positive definite: G, or -H2 for a
    neural policy, where it need not be. Safeguard (Steihaug 1983): at the first search
    direction p with p^T A p <= 0 the iteration stops and returns the iterate so far, or b
    itself if that is still 0; every iterate of CG on the positive definite part keeps b^T x >
    0, so the result is an ascent direction for b = grad U. Stops when |r| <= tolerance |b| or
    after max_iterations (default len(b)) products. Never NaN: a non-finite product raises
    NonFiniteCurvature. Damping (Tikhonov, as TRPO's cg_damping and Martens 2010's lambda, but
    relative so that rescaling A leaves x's direction alone): CG runs on A + lambda I with lambda =
    damping x b^T A b / b^T b, A's curvature along b, read off the first product. Diagnostics:
    cg_iterations, cg_residual (|r| / |b|, of the damped system), negative_curvature,
    safeguarded, damping_lambda."""
    if not torch.isfinite(b).all():
        raise NonFiniteCurvature("conjugate_gradient: the right-hand side is not finite")
    limit = len(b) if max_iterations is None else max_iterations
    x, r = torch.zeros_like(b), b.clone()
    p, squared = r.clone(), (r @ r).item()
    scale = squared**0.5
    report = {"cg_iterations": 0, "cg_residual": 0.0, "negative_curvature": False}
    lam = 0.0
    if scale == 0:
        return x, {**report, "safeguarded": False, "damping_lambda": lam}
    for iteration in range(limit):
        if squared**0.5 <= tolerance * scale:
            break
        Ap = product(p)
        if not torch.isfinite(Ap).all():
            raise NonFiniteCurvature("conjugate_gradient: a curvature product is not finite")
        if iteration == 0:  # p = b: A's curvature along b sets the damping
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
