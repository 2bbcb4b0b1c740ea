"""The first Gauss-Newton method (Furmston, Lever & Barber, JMLR 2016; paper-notes 3.3, a
reconstruction: the reachable sources do not state its matrix):
p = (-(H1' + H2))^-1 grad U with H1' + H2 = E_{p_gamma Q}[grad grad^T pi / pi],
H1' = E_{p_gamma Q}[grad log pi grad^T log pi]. It keeps the part of H = H1' + H2 + H12 + H12^T
that does not differentiate Q; H12 + H12^T vanishes at an optimum where the policy is value
consistent. Unlike -H2, -(H1' + H2) need not be positive definite (H1' >= 0 offsets H2 <= 0), so
the safeguard of pgn.core.linalg makes it an ascent direction and says when it acted."""

from pgn.core.linalg import safeguarded_solve
from pgn.core.statistics import Direction, Statistics, needs
from pgn.directions import registry


@needs("h1", "h2")
def gauss_newton(stats: Statistics, floor: float = 1e-8) -> Direction:
    stats.require("gauss_newton", "h1", "h2")
    p, diagnostics = safeguarded_solve(-(stats.h1 + stats.h2), stats.gradient, floor)
    return Direction(p, (stats.gradient @ p).item(), "gauss_newton", diagnostics)


registry.register("gauss_newton", gauss_newton, registry.Floor)
