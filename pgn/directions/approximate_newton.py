"""Approximate Newton (eq. (8)): p = (-H2)^-1 grad U with H2 = E_{p_gamma Q}[grad grad^T log pi]
(eq. (9)). The supplement's `v + alpha H2^-1 grad U` (6.4) is a sign slip: H2 <= 0, so the ascent
form uses -H2. The direction is affine invariant (supplement 6.4); where -H2 is not positive
definite (a learned variance, sampling noise) pgn.core.linalg's safeguard applies and is
reported."""

from pgn.core.linalg import safeguarded_solve
from pgn.core.statistics import Direction, Statistics, needs
from pgn.directions import registry


@needs("h2")
def approximate_newton(stats: Statistics, floor: float = 1e-8) -> Direction:
    stats.require("approximate_newton", "h2")
    p, diagnostics = safeguarded_solve(-stats.h2, stats.gradient, floor)
    return Direction(p, (stats.gradient @ p).item(), "approximate_newton", diagnostics)


registry.register("approximate_newton", approximate_newton, registry.Floor)
