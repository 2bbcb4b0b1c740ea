"""Estimators turn samples, or an exact model, into a `Statistics` record."""

from pgn.estimators.episodes import Episodes, EpisodeSampling, play
from pgn.estimators.forward import ForwardSampling
from pgn.estimators.likelihood import WeightedLikelihood
from pgn.estimators.recurrent import RecurrentState

__all__ = [
    "EpisodeSampling",
    "Episodes",
    "ForwardSampling",
    "RecurrentState",
    "WeightedLikelihood",
    "play",
]
