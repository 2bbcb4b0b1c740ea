"""Backtracking line search with the Armijo condition on a deterministic objective
(Nocedal & Wright 2006, Alg. 3.1; the arm experiment used minFunc's, supplement 6.7).

Accept alpha when U(w + alpha p) >= U(w) + c1 alpha (grad U . p); otherwise halve alpha. The
initial trial is `initial` on the first iteration and min(growth * previous, max_step) after it
("twice the previous step", minFunc's option). A direction that is not an ascent direction
(slope <= 0) gets alpha = 0 and says so.
"""

from dataclasses import dataclass

from pgn.steps.base import Step


@dataclass(frozen=True)
class Backtracking:
    initial: float = 1.0
    growth: float = 2.0
    c1: float = 1e-4
    max_halvings: int = 60
    max_step: float = 1e6

    def __post_init__(self):
        if not self.initial > 0:
            raise ValueError(f"Backtracking: initial must be > 0, got {self.initial}")
        if not 0 < self.c1 < 1:
            raise ValueError(f"Backtracking: c1 must lie in (0, 1), got {self.c1}")
        if not self.growth >= 1:
            raise ValueError(f"Backtracking: growth must be >= 1, got {self.growth}")

    def __call__(self, params, direction, evaluate, *, iteration, previous=None, seed=None):
        if direction.slope <= 0:
            return Step(0.0, info={"ascent": 0.0})
        start = evaluate(params, seed)
        samples = start.samples
        alpha = self.initial if not previous else min(self.growth * previous, self.max_step)
        for halving in range(self.max_halvings + 1):
            value = evaluate(params + alpha * direction.vector, seed)
            samples += value.samples
            if value.score >= start.score + self.c1 * alpha * direction.slope:
                return Step(alpha, value.score, halving + 2, samples, {"halvings": halving})
            alpha /= 2
        return Step(
            0.0, start.score, self.max_halvings + 2, samples, {"halvings": self.max_halvings}
        )
