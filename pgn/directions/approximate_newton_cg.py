"""Approximate Newton without forming H2 (issue 10): p solves (-H2) p = grad U (eq. (8)) by
conjugate gradients on H2-vector products (pgn.core.linalg.conjugate_gradient), stopping at negative
curvature, which a neural policy's H2 can have (the safeguard is reported). For any d: memory
is that of a few vectors plus the product's.

optimiser.curvature=gauss_newton solves with H2's Gauss-Newton part instead (Statistics.h2_gn:
the head's curvature through the network's Jacobian), which is negative semidefinite for
non-negative weights whatever the network where the head is log-concave (a categorical head; a
Gaussian one in its means, not its log-stds: pgn.TorchPolicy.likelihood_gn_product)."""

from dataclasses import dataclass

from pgn.core.linalg import conjugate_gradient
from pgn.core.statistics import Direction, Statistics, needs
from pgn.directions import registry


@needs("h2", products=True)
def approximate_newton_cg(
    stats: Statistics,
    tolerance: float = 1e-10,
    max_iterations: int | None = None,
    damping: float = 0.0,
    damping_scale: str = "absolute",
    tolerance_scale: str = "absolute",
    curvature: str = "full",
) -> Direction:
    h2 = stats.operator(CURVATURE[curvature], "approximate_newton_cg")
    p, diagnostics = conjugate_gradient(
        lambda v: -h2(v),
        stats.gradient,
        tolerance=tolerance,
        max_iterations=max_iterations,
        damping=damping,
        damping_scale=damping_scale,
        tolerance_scale=tolerance_scale,
    )
    return Direction(p, (stats.gradient @ p).item(), "approximate_newton_cg", diagnostics)


CURVATURE = {"full": "h2", "gauss_newton": "h2_gn"}  # optimiser.curvature -> Statistics field


@dataclass
class ApproximateNewtonCG(registry.ConjugateGradient):
    """The CG options, and `curvature`: full (H2, eq. (9)) | gauss_newton (its Gauss-Newton
    part)."""

    ADDED = (*registry.ConjugateGradient.ADDED, "curvature")

    curvature: str = "full"

    def check(self) -> None:
        super().check()
        self.require("curvature", self.curvature in CURVATURE, f"one of {sorted(CURVATURE)}")

    def reads(self, needs: frozenset) -> frozenset:
        return (needs - {"h2"}) | {CURVATURE[self.curvature]}

    def arguments(self) -> dict:
        return {**super().arguments(), "curvature": self.curvature}


registry.register("approximate_newton_cg", approximate_newton_cg, ApproximateNewtonCG)
