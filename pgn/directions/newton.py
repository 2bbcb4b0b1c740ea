"""Newton's method: p = (-H)^-1 grad U with the full Hessian H = H1 + H2 (eq. (5)). H is
indefinite in general (paper-notes 4.2): the safeguard flips negative curvature, so the direction
stays an ascent direction, and the diagnostics count the flips."""

from pgn.core.linalg import safeguarded_solve
from pgn.core.statistics import Direction, Statistics, needs
from pgn.directions import registry


@needs("hessian")
def newton(stats: Statistics, floor: float = 1e-8) -> Direction:
    stats.require("newton", "hessian")
    p, diagnostics = safeguarded_solve(-stats.hessian, stats.gradient, floor)
    return Direction(p, (stats.gradient @ p).item(), "newton", diagnostics)


registry.register("newton", newton, registry.Floor)
