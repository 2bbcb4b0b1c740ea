"""Estimators turn samples, or an exact model, into a `Statistics` record."""

from pgn.estimators.forward import ForwardSampling
from pgn.estimators.likelihood import WeightedLikelihood
from pgn.estimators.recurrent import RecurrentState

__all__ = ["ForwardSampling", "RecurrentState", "WeightedLikelihood"]
