"""Steepest gradient ascent: p = grad U (eq. (4))."""

from pgn.core.statistics import Direction, Statistics, needs
from pgn.directions import registry


@needs()
def steepest(stats: Statistics) -> Direction:
    g = stats.gradient
    return Direction(g.clone(), (g @ g).item(), "steepest")


registry.register("steepest", steepest)
