"""Line searches on a deterministic objective: the five that the arm experiment tried with minFunc
(supplement 6.7), written here for ascent on phi(alpha) = U(w + alpha p), phi'(0) = grad U . p > 0.
Internally each minimises f = -phi (Nocedal & Wright 2006, ch. 3; Schmidt's minFunc option names).

Methods (`step.method`):
    halving        Armijo backtracking, alpha <- alpha / 2          (minFunc LS_type 0, interp 0)
    interpolation  Armijo backtracking to the minimiser of a quadratic, then a cubic, through the
                   function values tried                            (LS_type 0, interp 1)
    cubic          Armijo backtracking to the minimiser of the cubic through the function values
                   and slopes at 0 and at the last trial            (LS_type 0, interp 2)
    bisection      strong Wolfe: bracket by doubling, zoom by bisection (LS_type 1, interp 0)
    wolfe          strong Wolfe: cubic extrapolation within [t + 0.01 (t - t_prev), 10 t], cubic
                   zoom safeguarded to the bracket's middle 80%     (LS_type 1, interp 1)
Armijo: phi(alpha) >= phi(0) + c1 alpha phi'(0); strong Wolfe adds |phi'(alpha)| <= c2 phi'(0).
Interpolated backtracking trials are kept in [1e-3, 0.6] x the last trial (minFunc's bounds).

First trial (`step.initialisation`, minFunc's LS_init 2 and 3, and its bounds): `quadratic`,
min(1, 2 (U_k - U_{k-1}) / phi'(0)), the step a quadratic through the last increase predicts;
`double`, min(1, 2 alpha_{k-1}). A non-positive guess falls back to `initial`, as is every first
iteration's trial. The bound 1 is `first_trial_max` (None: unbounded); `max_step` (None: no
cap) caps every trial, extrapolations included.

A search never raises on its objective: a non-finite value (or gradient) is rejected like a trial
that fails the conditions, and a search that runs out of evaluations, or whose trials no longer
move w in floating point, returns the best point it evaluated (alpha 0 if none beat phi(0)).
A strong-Wolfe zoom that cannot finish returns the end of its bracket with the lower value, as
minFunc does. Step.reason says why a search stopped: armijo | wolfe | max_step | bracket |
best_found | no_progress | not_ascent | not_finite_start.

Each search is a generator that yields trial steps and is sent back (f, f') at each, or None when
the trial point equals w in floating point; calling a LineSearch runs one search, `lockstep` runs
one per row of a batch, evaluating every pending trial in one batched call.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from dataclasses import dataclass

import torch

from pgn.steps import registry
from pgn.steps.base import Evaluation, Step

METHODS = ("halving", "interpolation", "cubic", "bisection", "wolfe")
INITIALISATIONS = ("double", "quadratic")
NEEDS_SLOPE = ("cubic", "bisection", "wolfe")
Trial = tuple[float, float] | None  # (f, f'(alpha)) at the trial, or None: w did not move
Search = Generator[float, Trial, tuple[float, float, str]]


def _cubic_minimiser(a, fa, ga, b, fb, gb):
    """Minimiser of the cubic through (a, fa, ga), (b, fb, gb) (N&W eq. 3.59), or None."""
    if a == b or not all(map(math.isfinite, (fa, ga, fb, gb))):
        return None
    d1 = ga + gb - 3 * (fa - fb) / (a - b)
    radicand = d1 * d1 - ga * gb
    if radicand < 0:
        return None
    d2 = math.copysign(math.sqrt(radicand), b - a)
    denominator = gb - ga + 2 * d2
    if denominator == 0:
        return None
    trial = b - (b - a) * (gb + d2 - d1) / denominator
    return trial if math.isfinite(trial) else None


@dataclass(frozen=True)
class LineSearch:
    method: str = "halving"
    initialisation: str = "double"
    initial: float = 1.0
    c1: float = 1e-4
    c2: float = 0.9
    first_trial_max: float | None = 1.0
    max_step: float | None = None
    max_evaluations: int = 60

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"LineSearch: method must be one of {METHODS}, got {self.method!r}")
        if self.initialisation not in INITIALISATIONS:
            raise ValueError(
                f"LineSearch: initialisation must be one of {INITIALISATIONS}, "
                f"got {self.initialisation!r}"
            )
        for key in ("initial", "first_trial_max", "max_step"):
            value = getattr(self, key)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ValueError(f"LineSearch: {key} must be finite and > 0, got {value}")
        if not 0 < self.c1 < self.c2 < 1:
            raise ValueError(f"LineSearch: need 0 < c1 < c2 < 1, got c1={self.c1}, c2={self.c2}")
        if self.max_evaluations < 1:
            raise ValueError(
                f"LineSearch: max_evaluations must be >= 1, got {self.max_evaluations}"
            )

    @property
    def needs_slope(self) -> bool:
        return self.method in NEEDS_SLOPE

    def _capped(self, alpha: float) -> float:
        return alpha if self.max_step is None else min(alpha, self.max_step)

    def first_trial(self, previous: dict | None, start: float, slope: float) -> float:
        """The first trial step from the last step taken ({"size", "start"}) and phi(0), phi'(0)."""
        if not previous or not previous.get("size"):
            return self._capped(self.initial)
        prior = previous.get("start")
        if self.initialisation == "double" or prior is None:
            guess = 2.0 * previous["size"]
        else:
            guess = 2.0 * (start - prior) / slope
        if not (math.isfinite(guess) and guess > 0):
            guess = self.initial
        if self.first_trial_max is not None:
            guess = min(guess, self.first_trial_max)
        return self._capped(guess)

    def search(self, start: float, slope: float, previous: dict | None) -> Search:
        """The search as a generator (see the module docstring): returns (alpha, f, reason)."""
        f0, g0 = -start, -slope
        alpha = self.first_trial(previous, start, slope)
        if self.method in ("bisection", "wolfe"):
            return (yield from self._wolfe(f0, g0, alpha))
        return (yield from self._armijo(f0, g0, alpha))

    @staticmethod
    def _trial(alpha: float, best: tuple[float, float]):
        """Ask for phi at alpha: (f, f', the best (alpha, f) so far), or None if w did not move."""
        trial = yield alpha
        if trial is None:
            return None
        value, slope = trial
        return value, slope, (alpha, value) if value < best[1] else best

    def _armijo(self, f0, g0, alpha) -> Search:
        best = (0.0, f0)
        older = None  # (alpha, f) of the trial before the last
        for _ in range(self.max_evaluations):
            if (got := (yield from self._trial(alpha, best))) is None:
                return (*best, "no_progress")
            value, slope, best = got
            if value <= f0 + self.c1 * alpha * g0:
                return alpha, value, "armijo"
            if not math.isfinite(value) or self.method == "halving":
                following = alpha / 2
            elif self.method == "cubic":
                following = _cubic_minimiser(0.0, f0, g0, alpha, value, slope)
            elif older is None:  # quadratic through f(0), f'(0), f(alpha)
                following = -g0 * alpha**2 / (2 * (value - f0 - g0 * alpha))
            else:  # cubic through f(0), f'(0) and the last two trials
                following = self._cubic_from_values(f0, g0, older, (alpha, value))
            if self.method != "halving":
                bounded = following is not None and math.isfinite(following)
                following = min(max(following, 1e-3 * alpha), 0.6 * alpha) if bounded else alpha / 2
            older = (alpha, value)
            alpha = following
        return (*best, "best_found")

    @staticmethod
    def _cubic_from_values(f0, g0, older, last):
        (a0, v0), (a1, v1) = older, last
        denominator = a0**2 * a1**2 * (a1 - a0)
        r1, r0 = v1 - f0 - g0 * a1, v0 - f0 - g0 * a0
        a = (a0**2 * r1 - a1**2 * r0) / denominator
        b = (-(a0**3) * r1 + a1**3 * r0) / denominator
        if abs(a) < 1e-300:
            return -g0 / (2 * b) if b != 0 else None
        return (-b + math.sqrt(max(b * b - 3 * a * g0, 0.0))) / (3 * a)

    def _wolfe(self, f0, g0, alpha) -> Search:
        best = (0.0, f0)
        previous = (0.0, f0, g0)
        for i in range(self.max_evaluations):
            if (got := (yield from self._trial(alpha, best))) is None:
                return (*best, "no_progress")
            value, slope, best = got
            current = (alpha, value, slope)
            if not math.isfinite(value) or not math.isfinite(slope):
                current = (alpha, math.inf, math.nan)
            if current[1] > f0 + self.c1 * alpha * g0 or (i > 0 and current[1] >= previous[1]):
                return (yield from self._zoom(f0, g0, previous, current, best, i + 1))
            if abs(slope) <= -self.c2 * g0:
                return alpha, value, "wolfe"
            if slope >= 0:
                return (yield from self._zoom(f0, g0, current, previous, best, i + 1))
            if self.max_step is not None and alpha >= self.max_step:
                return alpha, value, "max_step"  # Armijo holds and phi still rises at the cap
            previous, alpha = current, self._extrapolate(previous, current)
        return (*best, "best_found")

    def _extrapolate(self, previous, current) -> float:
        (a0, f0, g0), (a1, f1, g1) = previous, current
        if self.method == "bisection":
            return self._capped(2 * a1)
        low, high = a1 + 0.01 * (a1 - a0), 10 * a1
        trial = _cubic_minimiser(a0, f0, g0, a1, f1, g1)
        if trial is None or not low <= trial <= high:
            trial = high
        return self._capped(trial)

    @staticmethod
    def _settle(f0, lo, hi) -> tuple[float, float, str]:
        """A zoom that ends without strong Wolfe returns the bracket's end with the lower f, as
        minFunc does (ties go to lo, which satisfies Armijo): on a plateau, where f equals f(0)
        in floating point, the run then moves on along it instead of stopping."""
        alpha, value = min((lo[0], lo[1]), (hi[0], hi[1]), key=lambda end: end[1])
        if alpha > 0 and value <= f0:
            return alpha, value, "bracket"
        return 0.0, f0, "no_progress"

    def _zoom(self, f0, g0, lo, hi, best, used) -> Search:
        """Shrink the bracket [lo, hi] (each (alpha, f, f'); lo has the lower f and satisfies
        Armijo) until a trial satisfies strong Wolfe."""
        for _ in range(self.max_evaluations - used):
            low, high = sorted((lo[0], hi[0]))
            trial = 0.5 * (low + high)
            if self.method == "wolfe":
                cubic = _cubic_minimiser(*lo, *hi)
                margin = 0.1 * (high - low)
                if cubic is not None and low + margin <= cubic <= high - margin:
                    trial = cubic
            if not low < trial < high:  # the bracket has collapsed in floating point
                return self._settle(f0, lo, hi)
            if (got := (yield from self._trial(trial, best))) is None:
                return self._settle(f0, lo, hi)
            value, slope, best = got
            if not (math.isfinite(value) and math.isfinite(slope)):
                hi = (trial, math.inf, math.nan)
            elif value > f0 + self.c1 * trial * g0 or value >= lo[1]:
                hi = (trial, value, slope)
            else:
                if abs(slope) <= -self.c2 * g0:
                    return trial, value, "wolfe"
                if slope * (hi[0] - lo[0]) >= 0:
                    hi = lo
                lo = (trial, value, slope)
        return self._settle(f0, lo, hi)

    def __call__(
        self, params, direction, evaluate, *, iteration, previous=None, seed=None, start=None
    ):
        """One search from params (d,) along direction.vector; `start` is U(params) where the
        caller knows it exactly (else it is evaluated)."""
        (step,) = self.lockstep(
            params[None],
            [direction],
            lambda rows, points: [evaluate(p, seed) for p in points],
            previous=[previous],
            starts=[start],
        )
        return step

    def lockstep(self, params, directions, evaluate, *, previous, starts=None):
        """One search per row of params (B, d), run in lockstep: every round evaluates all the
        pending trials of the batch in one call `evaluate(rows, points (n, d)) -> [Evaluation]`,
        rows naming the row of params each point belongs to (each row may be its own problem).
        directions: B Directions; previous, starts: per row (None: unknown). -> B Steps."""
        count = params.shape[0]
        starts = list(starts) if starts is not None else [None] * count
        used, samples = [0] * count, [0] * count
        unknown = [i for i in range(count) if starts[i] is None and directions[i].slope > 0]
        if unknown:
            for i, result in zip(unknown, evaluate(unknown, params[unknown]), strict=True):
                used[i], samples[i] = 1, result.samples
                starts[i] = result.score if math.isfinite(result.score) else None
        steps: list[Step | None] = [None] * count
        searches, pending, first = {}, {}, {}
        for i, d in enumerate(directions):
            if not (math.isfinite(d.slope) and d.slope > 0) or starts[i] is None:
                ascent = math.isfinite(d.slope) and d.slope > 0
                reason = "not_finite_start" if ascent else "not_ascent"
                steps[i] = Step(0.0, starts[i], used[i], samples[i], {}, reason)
                continue
            first[i] = self.first_trial(previous[i], starts[i], d.slope)
            searches[i] = self.search(starts[i], d.slope, previous[i])
            pending[i] = next(searches[i])
        while pending:
            rows = list(pending)
            alphas = torch.tensor([pending[i] for i in rows], dtype=params.dtype)
            vectors = torch.stack([directions[i].vector for i in rows])
            points = params[rows] + alphas[:, None] * vectors  # (n, d)
            moved = (points != params[rows]).any(1).tolist()
            trials = [m for m in range(len(rows)) if moved[m]]
            results = iter(evaluate([rows[m] for m in trials], points[trials]))
            for m, i in enumerate(rows):
                trial = None
                if moved[m]:
                    result = next(results)
                    used[i], samples[i] = used[i] + 1, samples[i] + result.samples
                    if self.needs_slope and result.gradient is None:
                        raise ValueError(
                            f"LineSearch(method={self.method!r}) needs evaluate() to give gradients"
                        )
                    trial = _score(result, directions[i].vector)
                try:
                    pending[i] = searches[i].send(trial)
                except StopIteration as stop:
                    alpha, value, reason = stop.value
                    info = {"start": starts[i], "first_trial": first[i]}
                    objective = -value if alpha > 0 else starts[i]
                    steps[i] = Step(alpha, objective, used[i], samples[i], info, reason)
                    del pending[i]
        return steps


def _score(result: Evaluation, vector: torch.Tensor) -> tuple[float, float]:
    """(f, f') = (-U, -grad U . p) at a trial, or (inf, nan) where either is not finite; f' is
    nan when evaluate() gives no gradient (only the Armijo searches without slopes use it)."""
    gradient = result.gradient
    finite = math.isfinite(result.score) and (
        gradient is None or bool(torch.isfinite(gradient).all())
    )
    if not finite:
        return (math.inf, math.nan)
    return (-result.score, math.nan if gradient is None else -(gradient @ vector).item())


LineSearchOptions = registry.options_for(
    LineSearch, "LineSearch's keys (the module's docstring: minFunc's options, supplement 6.7)."
)
registry.register("line_search", LineSearchOptions)
