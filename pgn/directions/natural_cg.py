"""Natural gradient without forming the Fisher (issue 10): p solves G p = grad U by conjugate
gradients on Fisher-vector products, TRPO's solver (Schulman et al. 2015) without its trust
region (the step rule chooses the length). G is positive semidefinite; the CG safeguard stops at
a null direction."""

from pgn.core.linalg import conjugate_gradient
from pgn.core.statistics import Direction, Statistics, needs
from pgn.directions import registry


@needs("fisher", products=True)
def natural_cg(
    stats: Statistics,
    tolerance: float = 1e-10,
    max_iterations: int | None = None,
    damping: float = 0.0,
    damping_scale: str = "absolute",
    tolerance_scale: str = "absolute",
) -> Direction:
    fisher = stats.operator("fisher", "natural_cg")
    p, diagnostics = conjugate_gradient(
        fisher,
        stats.gradient,
        tolerance=tolerance,
        max_iterations=max_iterations,
        damping=damping,
        damping_scale=damping_scale,
        tolerance_scale=tolerance_scale,
    )
    return Direction(p, (stats.gradient @ p).item(), "natural_cg", diagnostics)


registry.register("natural_cg", natural_cg, registry.ConjugateGradient)
