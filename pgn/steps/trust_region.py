"""TRPO's step (Schulman et al. 2015, appendix C) for any direction p: the quadratic step to the
KL radius, then backtracking on the exact KL and the surrogate.

    alpha_0 = sqrt(2 max_kl / p^T G p),   alpha_j = shrink^j alpha_0,  j = 0 .. max_backtracks
The first alpha_j whose policy w + alpha_j p has an exact mean per-state KL(pi_w || pi_w') <=
max_kl on the estimate's own states and a surrogate that improves, L(w') - L(w) > 0 (both from
Statistics.surrogate, no samples drawn), is the step; if none does, the step is 0 (reason
"no_improvement"), logged. G is the estimate's Fisher as a product: with the step estimator's
uniform state weighting it is the Fisher of the mean per-state KL (pgn.estimators.step_batches),
so alpha_0 is TRPO's own. Approximate Newton's and natural gradient's steps then differ only in
where they point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pgn.steps import registry
from pgn.steps.base import Step


@dataclass(frozen=True)
class TrustRegion:
    max_kl: float = 0.01
    shrink: float = 0.8
    max_backtracks: int = 10
    needs = frozenset({"fisher", "surrogate"})

    def __post_init__(self):
        if not self.max_kl > 0:
            raise ValueError(f"TrustRegion: max_kl must be > 0, got {self.max_kl}")
        if not 0 < self.shrink < 1:
            raise ValueError(f"TrustRegion: shrink must lie in (0, 1), got {self.shrink}")
        if self.max_backtracks < 0:
            raise ValueError(f"TrustRegion: max_backtracks must be >= 0, got {self.max_backtracks}")

    def __call__(
        self,
        params,
        direction,
        evaluate,
        *,
        iteration,
        previous=None,
        seed=None,
        start=None,
        metric=None,
        stats=None,
    ):
        """metric: v (d,) -> G v (d,); stats: the iteration's Statistics (its surrogate)."""
        if metric is None or stats is None or stats.surrogate is None:
            raise ValueError("TrustRegion: needs the estimate's Fisher product and surrogate")
        p = direction.vector
        curvature = (p @ metric(p)).item()
        if not curvature > 0:
            return Step(0.0, info={"kl_curvature": curvature}, reason="flat_metric")
        full = math.sqrt(2 * self.max_kl / curvature)
        for backtracks in range(self.max_backtracks + 1):
            alpha = full * self.shrink**backtracks
            gain, kl = stats.surrogate(params + alpha * p)
            info = {"kl_curvature": curvature, "kl": kl, "surrogate_gain": gain,
                    "backtracks": float(backtracks)}  # fmt: skip
            if kl <= self.max_kl and gain > 0:
                return Step(alpha, info=info, reason="accepted")
        return Step(0.0, info=info, reason="no_improvement")


TrustRegionOptions = registry.options_for(
    TrustRegion,
    "max_kl: the mean per-state KL radius; shrink and max_backtracks: the backtracking.",
)
registry.register("trust_region", TrustRegionOptions, needs=TrustRegion.needs)
