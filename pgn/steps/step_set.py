"""A step-size set searched with common random numbers (the Tetris protocol, supplement 6.6).

The direction is normalised to unit length; every candidate w + alpha p / |p| is scored by
`evaluate(., seed)` with the SAME seed (one simulator seed for every alpha, and for every
optimiser at that iteration), and the best score wins (the first of equals, so ties go to the
smaller step when the candidates are sorted).

With tolerance z > 0 (not in the paper; issue 8's step rule for noisy scores) the rule takes the
smallest candidate whose score is within z standard errors of the best one's, at z = 1 the
one-standard-error rule of model selection (Breiman et al. 1984, Classification and Regression
Trees): a longer step must win by more than the noise of the evaluation's episodes. It needs the
evaluation's standard error (Evaluation.stderr).

Its diagnostics hold every candidate's score (`score/<alpha>`) and whether the chosen one is the
smallest or largest of the set (`at_edge`); with a tolerance also the best score's standard
error (`stderr`) and the unit step the best score alone would have taken (`argmax_step`).
"""

import math
from dataclasses import dataclass, field

from pgn.steps import registry
from pgn.steps.base import Step


@dataclass(frozen=True)
class StepSet:
    candidates: tuple[float, ...]
    tolerance: float = 0.0

    def __post_init__(self):
        if not self.candidates or any(not a > 0 for a in self.candidates):
            raise ValueError(f"StepSet: candidates must be positive, got {self.candidates}")
        if not (self.tolerance >= 0 and math.isfinite(self.tolerance)):
            raise ValueError(f"StepSet: tolerance must be finite and >= 0, got {self.tolerance}")

    def __call__(
        self, params, direction, evaluate, *, iteration, previous=None, seed=None, start=None
    ):
        if seed is None:
            raise ValueError("StepSet: needs the iteration's line-search seed (got None)")
        norm = direction.vector.norm().item()
        if norm == 0:
            return Step(0.0, info={"unit_step": 0.0})
        unit = direction.vector / norm
        results = [evaluate(params + alpha * unit, seed) for alpha in self.candidates]
        best = max(range(len(results)), key=lambda i: results[i].score)
        chosen, extra = best, {}
        if self.tolerance > 0:
            stderr = results[best].stderr
            if stderr is None or not math.isfinite(stderr):
                raise ValueError(
                    f"StepSet: tolerance={self.tolerance} needs the score's standard error, "
                    f"but the task's evaluation gave stderr={stderr} (a sampled task gives it "
                    "from 2 or more episodes)"
                )
            floor = results[best].score - self.tolerance * stderr
            near = [i for i, r in enumerate(results) if r.score >= floor]
            chosen = min(near, key=lambda i: self.candidates[i])
            extra = {"stderr": stderr, "argmax_step": self.candidates[best]}
        scores = {f"score/{a:g}": r.score for a, r in zip(self.candidates, results, strict=True)}
        edge = self.candidates[chosen] in (min(self.candidates), max(self.candidates))
        return Step(
            self.candidates[chosen] / norm,
            results[chosen].score,
            len(results),
            sum(r.samples for r in results),
            {"unit_step": self.candidates[chosen], "at_edge": float(edge), **scores, **extra},
        )


@dataclass
class StepSetOptions(registry.StepOptions):
    """candidates: the step sizes scored on the unit direction with one seed (common random
    numbers); tolerance > 0: the smallest candidate scoring within `tolerance` standard errors
    of the best (z = 1: the one-standard-error rule)."""

    ADDED = ("tolerance",)

    candidates: list[float] = field(default_factory=lambda: [0.1, 0.5, 1.0, 2.0, 4.0])
    tolerance: float = 0.0

    def build(self, iterations: int) -> StepSet:
        return StepSet(tuple(self.candidates), self.tolerance)


registry.register("step_set", StepSetOptions)
