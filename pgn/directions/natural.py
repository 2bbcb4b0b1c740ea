"""Natural gradient ascent (Kakade 2002): p = G^-1 grad U, G the state-averaged Fisher
E_{p_gamma}[grad log pi grad^T log pi] (paper-notes 4.5). G is singular along features with no
variance under pi; the eigenvalue safeguard of pgn.core.linalg handles that and reports it."""

from pgn.core.linalg import safeguarded_solve
from pgn.core.statistics import Direction, Statistics, needs
from pgn.directions import registry


@needs("fisher")
def natural(stats: Statistics, floor: float = 1e-8) -> Direction:
    stats.require("natural", "fisher")
    p, diagnostics = safeguarded_solve(stats.fisher, stats.gradient, floor)
    return Direction(p, (stats.gradient @ p).item(), "natural", diagnostics)


registry.register("natural", natural, registry.Floor)
