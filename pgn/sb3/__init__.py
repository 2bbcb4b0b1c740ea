"""Approximate Newton inside Stable-Baselines3 (pip install 'pgn[sb3]'): ApproximateNewton is
sb3-contrib's TRPO with one change, the matrix its conjugate gradient solves with."""

from pgn.sb3.approximate_newton import ApproximateNewton

__all__ = ["ApproximateNewton"]
