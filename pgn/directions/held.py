"""Directions with some parameters held fixed (the arm's noise protocols, supplement 6.7: sigma
frozen for some or all of the run).

Every optimiser but EM works on the restricted statistics (the gradient's free entries and the
free block of its curvature: the optimiser's own method in the free subspace) and its direction
is zero on the held parameters, so they keep their bits. EM's direction is its M-step with the
held entries zeroed, which is the M-step over the free parameters when Q(w, w_k) separates in
the held block; for the linear-Gaussian policy the weighted least squares for (K, m) does not
involve sigma, so it does there.
"""

import torch

from pgn.core.statistics import Direction, Statistics


def held_fixed(
    choose, stats: Statistics, params: torch.Tensor, held: torch.Tensor, *, restrict: bool
) -> Direction:
    """choose(stats, params) -> Direction, applied with the parameters `held` (indices) fixed:
    on the restricted statistics (restrict=True), or on all and then zeroed there (EM)."""
    free = torch.ones(params.shape[0], dtype=torch.bool)
    free[held] = False
    vector = torch.zeros_like(params)
    if not restrict:
        direction = choose(stats, params)
        vector[free] = direction.vector[free]
    else:
        direction = choose(stats.restricted(free.nonzero().squeeze(1)), params[free])
        vector[free] = direction.vector
    slope = (stats.gradient @ vector).item()
    return Direction(vector, slope, direction.name, {**direction.diagnostics, "held": len(held)})
