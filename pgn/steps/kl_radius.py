"""A step to a fixed radius of the policy's KL divergence: alpha = sqrt(2 delta / p^T G p).

Near w, KL(pi_w || pi_{w + alpha p}) weighted over the states as the estimator's Fisher G weights
them (eq. 8's metric, the same estimate natural gradient uses; for episodes, the discounted sum
over an episode's states, averaged over episodes) is (alpha^2 / 2) p^T G p to second order, so
this alpha moves the policy by about delta whatever the direction's length. It is TRPO's step
(Schulman et al. 2015, appendix C: beta = sqrt(2 delta / s^T A s)) without its backtracking on a
surrogate, and it lets two directions be compared at one policy change: approximate Newton's
and natural gradient's differ only in where they point. It draws no samples: G comes as a
product from the estimate of this iteration (the rule `needs` the Fisher).
"""

from dataclasses import dataclass

from pgn.steps import registry
from pgn.steps.base import Step


@dataclass(frozen=True)
class KLRadius:
    max_kl: float = 0.01
    needs = frozenset({"fisher"})

    def __post_init__(self):
        if not self.max_kl > 0:
            raise ValueError(f"KLRadius: max_kl must be > 0, got {self.max_kl}")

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
        """metric: v (d,) -> G v (d,), the Fisher of this iteration's estimate."""
        if metric is None:
            raise ValueError("KLRadius: needs the Fisher product (metric) of the estimate")
        p = direction.vector
        curvature = (p @ metric(p)).item()
        if not curvature > 0:  # p in G's null space (or p = 0): no KL to measure it by
            return Step(0.0, info={"kl_curvature": curvature}, reason="flat_metric")
        return Step((2 * self.max_kl / curvature) ** 0.5, info={"kl_curvature": curvature})


KLRadiusOptions = registry.options_for(
    KLRadius,
    "max_kl: the KL divergence (weighted as the Fisher weights states) a step moves by.",
    added=("max_kl",),  # its checkpoints once lacked it (the shared step config's last key)
)
registry.register("kl_radius", KLRadiusOptions, needs=KLRadius.needs)
