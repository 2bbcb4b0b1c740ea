"""The two records that flow down the data path: `Statistics` (estimator -> direction) and
`Direction` (direction -> step).

All tensors are float64. `d` is the number of policy parameters.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import torch


@dataclass(frozen=True)
class Statistics:
    """What an estimator knows about U at the current parameters w_k.

    The six quantities (Furmston & Barber 2012; eq. numbers of the NIPS paper):
        objective  ()      U(w), eq. (1)
        gradient   (d,)    grad U = E_{p_gamma Q}[grad log pi], eq. (4)
        h2         (d, d)  H2 = E_{p_gamma Q}[grad grad^T log pi], eq. (9)
        d2         (d,)    diag(H2)
        fisher     (d, d)  G = E_{p_gamma}[grad log pi grad^T log pi] (Kakade 2002)
        hessian    (d, d)  the full Hessian H = H1 + H2, eq. (5), or None where unknown
        h1         (d, d)  H1' = E_{p_gamma Q}[grad log pi grad^T log pi], the part of H1 that the
                           journal version's first Gauss-Newton method keeps (H = H1' + H2 +
                           H12 + H12^T; paper-notes 3.3), or None where the estimator lacks it
    Metadata:
        stderr     the standard error of each sampled quantity (same shapes), None when exact
        samples    state-action samples drawn to build this record (0 when exact)
        likelihood the EM objective Q(w, w_k) of eq. (10)-(11), None where the estimator
                   keeps no samples (streamed estimators)
        info       estimator diagnostics (floats), logged by the trainer
    An estimator told what a direction needs (`needs`) may leave the curvatures it does not
    need as None; `require` names what is missing.
    """

    objective: torch.Tensor
    gradient: torch.Tensor
    h2: torch.Tensor | None = None
    d2: torch.Tensor | None = None
    fisher: torch.Tensor | None = None
    hessian: torch.Tensor | None = None
    h1: torch.Tensor | None = None
    h2_gn: torch.Tensor | None = None
    stderr: Statistics | None = None
    samples: int = 0
    likelihood: Any = field(default=None, repr=False)  # pgn.estimators.likelihood's, or None
    info: dict[str, float] = field(default_factory=dict)
    # v -> H2 v and v -> G v where the estimator gives products and not the matrices (d large)
    h2_product: Callable | None = field(default=None, repr=False)
    fisher_product: Callable | None = field(default=None, repr=False)
    # v -> H2_GN v, the Gauss-Newton part of H2 for a network policy (its head's curvature
    # pulled back through the network's Jacobian; pgn.TorchPolicy.likelihood_gn_product)
    h2_gn_product: Callable | None = field(default=None, repr=False)
    # v -> K v, K = (1/M) sum_m F(s_m) over the estimate's M states: the Hessian at w of the
    # mean per-state KL(pi_w || pi_w'), TRPO's measure (step=kl_radius and trust_region with
    # step.kl=states); the Fisher above weights the states as eq. (8) does instead
    kl_product: Callable | None = field(default=None, repr=False)
    # w' (d,) -> (gain, kl) on the estimate's own samples, none drawn: the surrogate's change
    # L(w') - L(w) = sum_t c_t (pi(a_t|s_t; w') / pi(a_t|s_t; w) - 1), c the gradient's weights,
    # and the mean over its states of KL(pi_w || pi_w'), TRPO's measure (step=trust_region)
    surrogate: Callable | None = field(default=None, repr=False)

    def operator(self, name: str, who: str, instead: str = "choose another optimiser") -> Callable:
        """v -> M v for M = h2, h2_gn, fisher or kl: the estimator's product, or the dense
        matrix's (kl has none)."""
        product = getattr(self, f"{name}_product")
        if product is not None:
            return product
        dense = getattr(self, name, None)
        if dense is None:
            raise ValueError(
                f"{who} needs Statistics.{name} or Statistics.{name}_product, which this "
                f"estimator did not compute; {instead}"
            )
        return lambda v: dense @ v

    def restricted(self, free: torch.Tensor) -> Statistics:
        """The statistics of U as a function of the parameters `free` (indices, (f,)) alone, the
        others held where they are: the gradient's entries and the curvatures' blocks. The
        likelihood and standard errors are dropped (they describe every parameter)."""
        block = lambda m: None if m is None else m[free][:, free]  # noqa: E731

        def restrict(product):  # the free block's product: embed, multiply, take the free part
            if product is None:
                return None

            def free_product(v):
                full = torch.zeros_like(self.gradient)
                full[free] = v
                return product(full)[free]

            return free_product

        return Statistics(
            objective=self.objective,
            gradient=self.gradient[free],
            h2=block(self.h2),
            d2=None if self.d2 is None else self.d2[free],
            fisher=block(self.fisher),
            hessian=block(self.hessian),
            h1=block(self.h1),
            samples=self.samples,
            info=self.info,
            h2_product=restrict(self.h2_product),
            fisher_product=restrict(self.fisher_product),
            h2_gn_product=restrict(self.h2_gn_product),
            surrogate=self.surrogate,  # of the full w', as a step rule moves every parameter
        )

    def require(self, who: str, *fields: str) -> None:
        """Raise a ValueError naming the fields that `who` needs and this record lacks."""
        missing = [f for f in fields if getattr(self, f) is None]
        if missing:
            raise ValueError(
                f"{who} needs Statistics.{', Statistics.'.join(missing)}, which this estimator "
                "did not compute; choose another optimiser"
            )


CURVATURES = ("h2", "d2", "fisher", "hessian", "h1", "likelihood")


def needs(*fields: str, products: bool = False):
    """Declare the Statistics fields (of CURVATURES) a direction reads, as its `needs`
    attribute: the trainer asks the estimator for those alone. products=True: the direction
    reads its curvatures through Statistics.operator, so an estimator's products suffice."""
    unknown = set(fields) - set(CURVATURES)
    if unknown:
        raise ValueError(f"needs: unknown Statistics fields {sorted(unknown)}")

    def declare(direction):
        direction.needs = frozenset(fields)
        direction.products = products
        return direction

    return declare


@dataclass(frozen=True)
class Direction:
    """A search direction and its diagnostics.

    vector     (d,)  the direction p; the update is w + alpha p
    slope      ()    grad U . p, positive for an ascent direction
    name             the optimiser that produced it
    diagnostics      curvature eigenvalue range, condition number, safeguard counts, ...
    """

    vector: torch.Tensor
    slope: float
    name: str
    diagnostics: dict[str, Any] = field(default_factory=dict)
