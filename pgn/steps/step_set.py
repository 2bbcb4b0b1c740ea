"""A step-size set searched with common random numbers (the Tetris protocol, supplement 6.6).

The direction is normalised to unit length; every candidate w + alpha p / |p| is scored by
`evaluate(., seed)` with the SAME seed (one simulator seed for every alpha, and for every
optimiser at that iteration), and the best score wins (the first of equals, so ties go to the
smaller step when the candidates are sorted). Its diagnostics hold every candidate's score
(`score/<alpha>`) and whether the chosen one is the smallest or largest of the set (`at_edge`).
"""

from dataclasses import dataclass

from pgn.steps.base import Step


@dataclass(frozen=True)
class StepSet:
    candidates: tuple[float, ...]

    def __post_init__(self):
        if not self.candidates or any(not a > 0 for a in self.candidates):
            raise ValueError(f"StepSet: candidates must be positive, got {self.candidates}")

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
        scores = {f"score/{a:g}": r.score for a, r in zip(self.candidates, results, strict=True)}
        edge = self.candidates[best] in (min(self.candidates), max(self.candidates))
        return Step(
            self.candidates[best] / norm,
            results[best].score,
            len(results),
            sum(r.samples for r in results),
            {"unit_step": self.candidates[best], "at_edge": float(edge), **scores},
        )
