"""A step to a fixed radius of the policy's KL divergence: alpha = sqrt(2 delta / p^T M p), or
sqrt(2 delta / p^T (M + damping I) p) with `damping` (sb3-contrib's TRPO sizes its step by the
damped product its conjugate gradient solved with, cg_damping 0.1).

Near w, a KL(pi_w || pi_{w + alpha p}) over the estimate's states is (alpha^2 / 2) p^T M p to
second order, M its Hessian, so this alpha moves the policy by about delta whatever the
direction's length. Which KL (`kl`):
    states  the mean over the estimate's states of the per-state KL, M = K = (1/M) sum F(s)
            (Statistics.kl_product): TRPO's measure, the same for every estimator's weighting
    fisher  the KL weighted as the estimator's Fisher G weights the states (eq. 8's metric, the
            estimate natural gradient uses): for episodes the discounted sum over an episode's
            states averaged over episodes, about sum_t gamma^t (18-99 on the classic control
            tasks) times the mean per-state KL
It is TRPO's step (Schulman et al. 2015, appendix C: beta = sqrt(2 delta / s^T A s)) without its
backtracking on a surrogate, and it lets two directions be compared at one policy change:
approximate Newton's and natural gradient's differ only in where they point. It draws no
samples: M comes as a product from the estimate of this iteration.
"""

from dataclasses import dataclass

from pgn.steps import registry
from pgn.steps.base import Step

KLS = {"states": "kl", "fisher": "fisher"}  # step.kl -> the Statistics product it reads


@dataclass(frozen=True)
class KLRadius:
    max_kl: float = 0.01
    kl: str = "states"
    damping: float = 0.0
    needs = frozenset({"fisher"})

    def __post_init__(self):
        if not self.max_kl > 0:
            raise ValueError(f"KLRadius: max_kl must be > 0, got {self.max_kl}")
        if not self.damping >= 0:
            raise ValueError(f"{type(self).__name__}: damping must be >= 0, got {self.damping}")
        if self.kl not in KLS:
            raise ValueError(f"KLRadius: kl must be one of {sorted(KLS)}, got {self.kl!r}")

    @property
    def metric(self) -> str:
        """The Statistics product (operator name) whose quadratic form the step is sized by."""
        return KLS[self.kl]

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
        """metric: v (d,) -> M v (d,), this iteration's estimate's product named by `metric`."""
        if metric is None:
            raise ValueError(f"KLRadius: needs the estimate's {self.metric} product (metric)")
        p = direction.vector
        curvature = (p @ metric(p)).item() + self.damping * (p @ p).item()
        if not curvature > 0:  # p in G's null space (or p = 0): no KL to measure it by
            return Step(0.0, info={"kl_curvature": curvature}, reason="flat_metric")
        return Step((2 * self.max_kl / curvature) ** 0.5, info={"kl_curvature": curvature})


KLRadiusOptions = registry.options_for(
    KLRadius,
    "max_kl: the KL divergence a step moves by; kl: which KL (states: the mean per-state KL, "
    "fisher: weighted as the estimator's Fisher weights states); damping: lambda of M + lambda I.",
    # its checkpoints once lacked max_kl (the shared step config's last key), and damping
    added=("max_kl", "damping"),
    former={"kl": "fisher"},  # checkpoints without `kl` were sized by the estimator's Fisher
)
registry.register("kl_radius", KLRadiusOptions, needs=KLRadius.needs)
