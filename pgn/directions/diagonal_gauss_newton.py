"""The diagonal of the first Gauss-Newton method (JMLR 2016; paper-notes 3.3):
p = (-diag(H1' + H2))^-1 grad U, O(d) per iteration and invariant to a rescaling of each parameter,
as the diagonal approximate Newton; the safeguard of pgn.core.linalg acts on entries that are not
negative (diag H1' >= 0 can outweigh diag H2 <= 0) and is reported."""

import torch

from pgn.core.linalg import safeguarded_divide
from pgn.core.statistics import Direction, Statistics, needs
from pgn.directions import registry


@needs("h1", "d2")
def diagonal_gauss_newton(stats: Statistics, floor: float = 1e-8) -> Direction:
    stats.require("diagonal_gauss_newton", "h1", "d2")
    curvature = torch.diagonal(stats.h1) + stats.d2
    p, diagnostics = safeguarded_divide(-curvature, stats.gradient, floor)
    return Direction(p, (stats.gradient @ p).item(), "diagonal_gauss_newton", diagnostics)


registry.register("diagonal_gauss_newton", diagonal_gauss_newton, registry.Floor)
