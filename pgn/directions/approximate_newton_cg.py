"""Approximate Newton without forming H2 (issue 10): p solves (-H2) p = grad U (eq. (8)) by
conjugate gradients on H2-vector products (pgn.core.linalg.conjugate_gradient), stopping at negative
curvature, which a neural policy's H2 can have (the safeguard is reported). For any d: memory
is that of a few vectors plus the product's."""

from pgn.core.linalg import conjugate_gradient
from pgn.core.statistics import Direction, Statistics, needs
from pgn.directions import registry


@needs("h2", products=True)
def approximate_newton_cg(
    stats: Statistics,
    tolerance: float = 1e-10,
    max_iterations: int | None = None,
    damping: float = 0.0,
) -> Direction:
    h2 = stats.operator("h2", "approximate_newton_cg")
    p, diagnostics = conjugate_gradient(
        lambda v: -h2(v),
        stats.gradient,
        tolerance=tolerance,
        max_iterations=max_iterations,
        damping=damping,
    )
    return Direction(p, (stats.gradient @ p).item(), "approximate_newton_cg", diagnostics)


registry.register("approximate_newton_cg", approximate_newton_cg, registry.ConjugateGradient)
