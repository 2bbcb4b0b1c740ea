"""Step rules: fixed, schedules, a step-size set with common random numbers, a line search, a KL
radius."""

from pgn.steps.base import Evaluation, Step
from pgn.steps.fixed import Fixed
from pgn.steps.kl_radius import KLRadius
from pgn.steps.line_search import LineSearch
from pgn.steps.schedules import InverseSqrt, LinearAnneal
from pgn.steps.step_set import StepSet
from pgn.steps.trust_region import TrustRegion

__all__ = [
    "Evaluation",
    "LineSearch",
    "Fixed",
    "InverseSqrt",
    "KLRadius",
    "LinearAnneal",
    "Step",
    "StepSet",
    "TrustRegion",
]
