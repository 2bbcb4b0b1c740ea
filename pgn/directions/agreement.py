"""How far apart the directions are on one set of statistics (issue 8's diagnostics): the angles
between steepest ascent, natural gradient, approximate Newton and its diagonal computed from the
same samples, and how close -H2 is to a multiple of the Fisher, ||(-H2)/c - G|| / ||G|| with the
best scalar c = <-H2, G> / <G, G> (Frobenius). A small residual means approximate Newton and natural
gradient nearly coincide: -H2 = sum_s p(s) V(s) F_s is c G when V is nearly constant."""

import math

import torch

from pgn.core.statistics import Statistics
from pgn.directions.approximate_newton import approximate_newton
from pgn.directions.diagonal_newton import diagonal_newton
from pgn.directions.natural import natural
from pgn.directions.steepest import steepest

COMPARED = {
    "steepest": steepest,
    "natural": natural,
    "approximate_newton": approximate_newton,
    "diagonal_newton": diagonal_newton,
}


def angle(a: torch.Tensor, b: torch.Tensor) -> float:
    """Degrees between two vectors (nan if either is zero), as 2 atan2(|u - v|, |u + v|) of the
    unit vectors u, v: accurate near 0 and 180 degrees, where acos of the cosine is not."""
    if a.norm() == 0 or b.norm() == 0:
        return math.nan
    u, v = a / a.norm(), b / b.norm()
    return math.degrees(2 * math.atan2((u - v).norm().item(), (u + v).norm().item()))


def agreement(stats: Statistics) -> dict[str, float]:
    """{"angle/A-B": degrees for each pair of COMPARED, "h2_fisher_scale": c,
    "h2_fisher_residual": ||(-H2)/c - G|| / ||G||}; nan where a quantity is undefined."""
    vectors = {name: make(stats).vector for name, make in COMPARED.items()}
    names = list(vectors)
    out = {
        f"angle/{a}-{b}": angle(vectors[a], vectors[b])
        for i, a in enumerate(names)
        for b in names[i + 1 :]
    }
    G, M = stats.fisher, -stats.h2
    scale = ((M * G).sum() / (G * G).sum()).item() if (G * G).sum() > 0 else math.nan
    fits = math.isfinite(scale) and scale != 0
    residual = (
        (torch.linalg.norm(M / scale - G) / torch.linalg.norm(G)).item() if fits else math.nan
    )
    return {**out, "h2_fisher_scale": scale, "h2_fisher_residual": residual}
