"""sb3-contrib's TRPO with approximate Newton's curvature (Furmston & Barber 2012, eq. (8)).

TRPO solves (F + lambda I) p = g by conjugate gradients, F the Hessian of the mean KL between
the new and the old policy over the batch (the Fisher), then sizes the step by s^T (F + lambda I)
s and backtracks on the exact KL and the surrogate. ApproximateNewton solves instead with

    -H2_GN = Hessian of sum_t w_t KL_t(pi || pi_old),   w_t = W_t / mean_t W_t   (t over the batch)

the Fisher weighted sample by sample by the curvature weights W (`h2_weights`):
    q_shift  W_t = R_t - min R, R the buffer's TD(lambda) returns (Q-hat): H2's Gauss-Newton
             part for a log-concave head, positive semidefinite (pgn's env.h2_weights=q_shift)
    q        W_t = R_t, which has the rewards' sign
    ones     W_t = 1: TRPO's own product; TRPO itself runs, bit for bit
and keeps everything else of TRPO: the step's size by the KL's product, the line search, the
critic, every argument. The weights are divided by their mean so that constant ones give TRPO's
matrix and `cg_damping` means for approximate Newton what it means for TRPO (pgn's
env.h2_scale=mean). For a categorical head this is H2's Gauss-Newton part exactly, for a
Gaussian in its means; the network's term of H2 (curvature="full" in pgn) is not offered.
"""

from __future__ import annotations

import copy
from contextlib import contextmanager
from typing import Any

import numpy as np
import torch as th
from sb3_contrib import TRPO
from stable_baselines3.common.distributions import kl_divergence

H2_WEIGHTS = ("q_shift", "q", "ones")


class ApproximateNewton(TRPO):
    """
    Approximate Newton: sb3-contrib's TRPO whose conjugate gradient solves with the Fisher
    weighted sample by sample by the curvature weights (module docstring).

    :param h2_weights: the curvature weights W: "q_shift" (Q-hat shifted to >= 0), "q" or
        "ones" (TRPO itself)
    :param curvature: "gauss_newton", H2's Gauss-Newton part (the only one SB3's graph gives)
    :param log_cosine: also solve TRPO's system and log the cosine of the two directions in the
        KL's metric (``train/curvature_cosine``); it costs a second conjugate gradient
    :param kwargs: every argument of :class:`sb3_contrib.TRPO`, with its meaning there
    """

    def __init__(
        self,
        *args,
        h2_weights: str = "q_shift",
        curvature: str = "gauss_newton",
        log_cosine: bool = False,
        **kwargs: Any,
    ):
        if h2_weights not in H2_WEIGHTS:
            raise ValueError(
                f"ApproximateNewton: h2_weights must be one of {H2_WEIGHTS}, got {h2_weights!r}"
            )
        if curvature != "gauss_newton":  # H2's network term is pgn's alone (curvature=full)
            raise ValueError(
                f"ApproximateNewton: curvature must be 'gauss_newton', got {curvature!r}"
            )
        self.h2_weights, self.curvature, self.log_cosine = h2_weights, curvature, log_cosine
        super().__init__(*args, **kwargs)

    def curvature_weights(self) -> th.Tensor:
        """w (n,): W / mean W over the whole rollout buffer, in its flattened order."""
        returns = th.as_tensor(self.rollout_buffer.returns.reshape(-1), device=self.device)
        weights = {"q_shift": returns - returns.min(), "q": returns, "ones": th.ones_like(returns)}[
            self.h2_weights
        ]
        scale = weights.abs().mean()
        return weights / scale if scale > 0 else th.ones_like(weights)

    def curvature_product(self):
        """v -> (-H2_GN + cg_damping I) v on the rollout buffer, by TRPO's own
        hessian_vector_product on the weighted KL's gradient."""
        buffer = self.rollout_buffer
        observations = buffer.to_torch(buffer.observations.reshape(-1, *buffer.obs_shape))
        with th.no_grad():  # a copy: get_distribution hands back one object, refilled each call
            old = copy.copy(self.policy.get_distribution(observations))
        new = self.policy.get_distribution(observations)
        per_sample = kl_divergence(new, old)
        if per_sample.dim() == 2:  # a Gaussian's dimensions, averaged as TRPO's .mean() does
            per_sample = per_sample.mean(-1)
        weighted = (self.curvature_weights().to(per_sample.dtype) * per_sample).mean()
        params, _, grad_kl, _ = self._compute_actor_grad(weighted, weighted)
        return lambda vector, retain_graph=True: self.hessian_vector_product(
            params, grad_kl, vector, retain_graph=retain_graph
        )

    def train(self) -> None:
        """TRPO's train(), its conjugate gradient handed approximate Newton's matrix.

        The smallest override: TRPO.train builds the KL's product and passes it to the module's
        conjugate_gradient_solver, then sizes the step with that same product. No method of
        TRPO holds the solve alone, so the solver is swapped for the duration of train() and
        solves with the curvature product while TRPO's KL product still sizes the step.
        """
        if self.h2_weights == "ones":  # TRPO's own matrix: TRPO itself
            super().train()
            return
        with self._solving_with_curvature():
            super().train()

    @contextmanager
    def _solving_with_curvature(self):
        import sb3_contrib.trpo.trpo as module

        original, logged = module.conjugate_gradient_solver, {}

        def solver(kl_product, b, max_iter=10, residual_tol=1e-10):
            product = self.curvature_product()
            calls = []

            def counted(vector, **kwargs):
                calls.append(1)
                return product(vector, **kwargs)

            direction = original(counted, b, max_iter=max_iter, residual_tol=residual_tol)
            residual = (b - product(direction)).norm() / b.norm().clamp(min=1e-30)
            logged.update(cg_iterations=len(calls) - 1, cg_residual=residual.item())
            if self.log_cosine:
                trpo = original(kl_product, b, max_iter=max_iter, residual_tol=residual_tol)
                inner = lambda x, y: float(x @ kl_product(y))  # noqa: E731
                cosine = inner(direction, trpo) / np.sqrt(
                    inner(direction, direction) * inner(trpo, trpo)
                )
                logged["curvature_cosine"] = cosine
            return direction

        module.conjugate_gradient_solver = solver
        try:
            yield
        finally:
            module.conjugate_gradient_solver = original
            for key, value in logged.items():
                self.logger.record(f"train/{key}", value)
