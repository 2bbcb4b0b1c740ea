"""Diagonal approximate Newton: p = (-D2)^-1 grad U, D2 = diag(H2) (paper-notes 3.1, 4.4).
O(d) per iteration and invariant to a rescaling of each parameter (supplement 6.4)."""

from pgn.core.linalg import safeguarded_divide
from pgn.core.statistics import Direction, Statistics, needs
from pgn.directions import registry


@needs("d2")
def diagonal_newton(stats: Statistics, floor: float = 1e-8) -> Direction:
    stats.require("diagonal_newton", "d2")
    p, diagnostics = safeguarded_divide(-stats.d2, stats.gradient, floor)
    return Direction(p, (stats.gradient @ p).item(), "diagonal_newton", diagnostics)


registry.register("diagonal_newton", diagonal_newton, registry.Floor)
