"""Step-size schedules of the nonlinear experiment (supplement 6.8), k = 1, 2, ...

InverseSqrt: alpha_k = alpha / sqrt(k) (steepest and natural gradient).
LinearAnneal: alpha_k = (1 - k/N) alpha + k/N, from alpha towards the natural step 1 at k = N
(approximate Newton).
"""

from dataclasses import dataclass

from pgn.steps import registry
from pgn.steps.base import Step


@dataclass(frozen=True)
class InverseSqrt:
    alpha: float

    def __post_init__(self):
        if not self.alpha > 0:
            raise ValueError(f"InverseSqrt: alpha must be > 0, got {self.alpha}")

    def __call__(
        self, params, direction, evaluate, *, iteration, previous=None, seed=None, start=None
    ):
        return Step(self.alpha / iteration**0.5)


@dataclass(frozen=True)
class LinearAnneal:
    alpha: float
    iterations: int

    def __post_init__(self):
        if not self.alpha > 0:
            raise ValueError(f"LinearAnneal: alpha must be > 0, got {self.alpha}")
        if self.iterations < 1:
            raise ValueError(f"LinearAnneal: iterations must be >= 1, got {self.iterations}")

    def __call__(
        self, params, direction, evaluate, *, iteration, previous=None, seed=None, start=None
    ):
        fraction = min(iteration / self.iterations, 1.0)
        return Step((1 - fraction) * self.alpha + fraction)


@dataclass
class InverseSqrtOptions(registry.StepOptions):
    alpha: float = 1.0

    def build(self, iterations: int) -> InverseSqrt:
        return InverseSqrt(self.alpha)


@dataclass
class LinearAnnealOptions(registry.StepOptions):
    alpha: float = 1.0

    def build(self, iterations: int) -> LinearAnneal:
        return LinearAnneal(self.alpha, iterations)


registry.register("inverse_sqrt", InverseSqrtOptions)
# its schedule is a function of the run's length: a run may not be extended
registry.register("linear_anneal", LinearAnnealOptions, extensible=False)
