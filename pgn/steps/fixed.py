"""A fixed step size alpha (EM's natural step is 1, supplement 6.8)."""

from dataclasses import dataclass

from pgn.steps import registry
from pgn.steps.base import Step


@dataclass(frozen=True)
class Fixed:
    alpha: float = 1.0

    def __post_init__(self):
        if not self.alpha > 0:
            raise ValueError(f"Fixed: alpha must be > 0, got {self.alpha}")

    def __call__(
        self, params, direction, evaluate, *, iteration, previous=None, seed=None, start=None
    ):
        return Step(self.alpha)


FixedOptions = registry.options_for(Fixed, "alpha: the step size of every iteration.")
registry.register("fixed", FixedOptions)
