"""Search directions: pure functions Statistics -> Direction, one per optimiser."""

from pgn.directions.approximate_newton import approximate_newton
from pgn.directions.approximate_newton_cg import approximate_newton_cg
from pgn.directions.diagonal_gauss_newton import diagonal_gauss_newton
from pgn.directions.diagonal_newton import diagonal_newton
from pgn.directions.em import em
from pgn.directions.gauss_newton import gauss_newton
from pgn.directions.natural import natural
from pgn.directions.natural_cg import natural_cg
from pgn.directions.newton import newton
from pgn.directions.steepest import steepest

__all__ = [
    "approximate_newton",
    "approximate_newton_cg",
    "diagonal_gauss_newton",
    "diagonal_newton",
    "em",
    "gauss_newton",
    "natural",
    "natural_cg",
    "newton",
    "steepest",
]
