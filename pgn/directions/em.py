"""Expectation maximisation (supplement 6.3): the M-step w* = argmax_w Q(w, w_k),
Q(w, w_k) = E_{p_gamma(z; w_k) Q(z; w_k)}[log pi(a|s; w)], as the direction p = w* - w_k (taken with
step 1). Closed-form weighted least squares for the Gaussian policies, converged damped Newton for
Gibbs (concave). When log pi is quadratic in w this is the approximate Newton step with alpha = 1
(paper-notes 4.6b)."""

import torch

from pgn.core.statistics import Direction, Statistics, needs
from pgn.directions import registry


@needs("likelihood")
def em(stats: Statistics, params: torch.Tensor) -> Direction:
    stats.require("em", "likelihood")  # the M-step's objective Q(w, w_k)
    target, diagnostics = stats.likelihood.maximise(params)
    p = target - params
    return Direction(p, (stats.gradient @ p).item(), "em", diagnostics)


registry.register("em", em, reads_params=True, step="fixed")
