"""TRPO's step (Schulman et al. 2015, appendix C) for any direction p: the quadratic step to the
KL radius, then backtracking on the exact KL and the surrogate.

    alpha_0 = sqrt(2 max_kl / p^T (K + damping I) p),   alpha_j = shrink^j alpha_0,
    j = 0 .. max_backtracks
The first alpha_j whose policy w + alpha_j p has an exact mean per-state KL < max_kl on the
estimate's own states and a surrogate that improves, L(w') - L(w) > 0 (both from
Statistics.surrogate, no samples drawn), is the step; if none does, the step is 0 (reason
"no_improvement"), logged. K is the Hessian of the mean per-state KL as a product
(Statistics.kl_product; step.kl=fisher takes the estimator's Fisher G instead, as KLRadius
does). The defaults are sb3-contrib's TRPO's, which pgn.experiments.trpo_parity checks stage by
stage on the same batch: alpha_0 from K damped by cg_damping = 0.1, 10 trials
(line_search_max_iter), the KL taken as KL(pi_w' || pi_w) (kl_order new_old; old_new is
Schulman et al.'s KL(pi_w || pi_w')). Approximate Newton's and natural gradient's steps then
differ only in where they point.
"""

from __future__ import annotations

from dataclasses import dataclass

from pgn.steps import registry
from pgn.steps.base import Step
from pgn.steps.kl_radius import KLRadius


@dataclass(frozen=True)
class TrustRegion(KLRadius):
    """KLRadius's step alpha_0, then TRPO's backtracking (the module docstring)."""

    damping: float = 0.1
    shrink: float = 0.8
    max_backtracks: int = 9
    kl_order: str = "new_old"
    needs = frozenset({"fisher", "surrogate"})

    def __post_init__(self):
        super().__post_init__()
        if self.kl_order not in KL_ORDERS:
            raise ValueError(
                f"TrustRegion: kl_order must be one of {KL_ORDERS}, got {self.kl_order!r}"
            )
        if not 0 < self.shrink < 1:
            raise ValueError(f"TrustRegion: shrink must lie in (0, 1), got {self.shrink}")
        if self.max_backtracks < 0:
            raise ValueError(f"TrustRegion: max_backtracks must be >= 0, got {self.max_backtracks}")

    def __call__(self, params, direction, evaluate, *, stats=None, **context):
        """stats: the iteration's Statistics (its surrogate); context as KLRadius's."""
        if stats is None or stats.surrogate is None:
            raise ValueError("TrustRegion: needs the estimate's surrogate (Statistics.surrogate)")
        first = super().__call__(params, direction, evaluate, **context)
        if first.size == 0:  # p in G's null space
            return first
        for backtracks in range(self.max_backtracks + 1):
            alpha = first.size * self.shrink**backtracks
            gain, kl = stats.surrogate(params + alpha * direction.vector, self.kl_order)
            info = {**first.info, "kl": kl, "surrogate_gain": gain, "backtracks": float(backtracks)}
            if kl < self.max_kl and gain > 0:
                return Step(alpha, info=info, reason="accepted")
        return Step(0.0, info=info, reason="no_improvement")


KL_ORDERS = ("new_old", "old_new")

TrustRegionOptions = registry.options_for(
    TrustRegion,
    "max_kl: the KL radius (kl: states, the mean per-state KL, or fisher, weighted as the "
    "estimator's Fisher; kl_order: KL(new || old) or KL(old || new)); damping: lambda of "
    "K + lambda I in alpha_0; shrink and max_backtracks: the backtracking.",
    # checkpoints without `kl` had alpha_0 from the estimator's Fisher, without `damping` and
    # `kl_order` an undamped alpha_0 and KL(old || new)
    former={"kl": "fisher", "damping": 0.0, "kl_order": "old_new"},
)
registry.register("trust_region", TrustRegionOptions, needs=TrustRegion.needs)
