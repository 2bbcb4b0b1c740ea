"""Line searches on a deterministic objective (the arm experiment used minFunc's; supplement 6.7),
written for ascent on phi(alpha) = U(w + alpha p), with phi'(0) = grad U . p > 0 (Nocedal &
Wright 2006, ch. 3, with the signs turned round).

Methods:
    halving        Armijo backtracking, alpha <- alpha / 2 (Alg. 3.1)
    interpolation  Armijo backtracking by the minimiser of a quadratic, then cubic, interpolant of
                   the values tried (section 3.5), each new trial kept in [0.1, 0.5] x the last
    wolfe          strong Wolfe conditions by bracketing and a cubic "zoom" on values and slopes
                   (Alg. 3.5, 3.6); needs the gradient from `evaluate`
Armijo: phi(alpha) >= phi(0) + c1 alpha phi'(0). Strong Wolfe adds |phi'(alpha)| <= c2 phi'(0).

First trial step (minFunc's options): `double`, twice the previous accepted step; `quadratic`,
2 (U_k - U_{k-1}) / phi'(0), the step that a quadratic through the last decrease predicts
(eq. 3.60); both `initial` on the first iteration, and capped at max_step. A direction that is not
an ascent direction (phi'(0) <= 0) gets alpha = 0 and says so; a trial whose value is not finite
(or whose gradient is not, where the task gives one) is rejected like one that fails the
conditions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from pgn.steps.base import Step

METHODS = ("halving", "interpolation", "wolfe")
INITIALISATIONS = ("double", "quadratic")


def _cubic_minimiser(a, fa, ga, b, fb, gb):
    """Minimiser of the cubic through (a, fa, ga), (b, fb, gb) (N&W eq. 3.59), or None."""
    d1 = ga + gb - 3 * (fa - fb) / (a - b)
    radicand = d1 * d1 - ga * gb
    if radicand < 0:
        return None
    d2 = math.copysign(math.sqrt(radicand), b - a)
    denominator = gb - ga + 2 * d2
    if denominator == 0:
        return None
    return b - (b - a) * (gb + d2 - d1) / denominator


@dataclass(frozen=True)
class LineSearch:
    method: str = "halving"
    initialisation: str = "double"
    initial: float = 1.0
    c1: float = 1e-4
    c2: float = 0.9
    max_step: float = 1e6
    max_evaluations: int = 60

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"LineSearch: method must be one of {METHODS}, got {self.method!r}")
        if self.initialisation not in INITIALISATIONS:
            raise ValueError(
                f"LineSearch: initialisation must be one of {INITIALISATIONS}, "
                f"got {self.initialisation!r}"
            )
        if not self.initial > 0:
            raise ValueError(f"LineSearch: initial must be > 0, got {self.initial}")
        if not 0 < self.c1 < self.c2 < 1:
            raise ValueError(f"LineSearch: need 0 < c1 < c2 < 1, got c1={self.c1}, c2={self.c2}")

    def _first_trial(self, previous, start: float, slope: float) -> float:
        if not previous or not previous.get("size"):
            return self.initial
        prior = previous.get("start")
        if self.initialisation == "double" or prior is None:
            return min(2.0 * previous["size"], self.max_step)
        gain = start - prior
        guess = 2.0 * gain / slope if gain > 0 else previous["size"]
        return min(max(guess, 1e-12), self.max_step)

    def __call__(self, params, direction, evaluate, *, iteration, previous=None, seed=None):
        slope = direction.slope
        if slope <= 0:
            return Step(0.0, info={"ascent": 0.0})
        # minimise f(alpha) = -U(w + alpha p): f'(0) = -slope < 0
        calls = {"n": 0, "samples": 0}

        def f(alpha, with_slope=False):
            result = evaluate(params + alpha * direction.vector, seed)
            calls["n"] += 1
            calls["samples"] += result.samples
            unusable = result.gradient is not None and not torch.isfinite(result.gradient).all()
            if not math.isfinite(result.score) or unusable:  # outside the domain: reject
                return math.inf, math.inf
            if not with_slope:
                return -result.score, None
            if result.gradient is None:
                raise ValueError("LineSearch(method='wolfe') needs evaluate() to give gradients")
            return -result.score, -(result.gradient @ direction.vector).item()

        f0, _ = f(0.0)
        alpha = self._first_trial(previous, -f0, slope)
        search = {"halving": self._armijo, "interpolation": self._armijo, "wolfe": self._wolfe}
        alpha, value = search[self.method](f, f0, -slope, alpha)
        info = {"start": -f0, "first_trial": self._first_trial(previous, -f0, slope)}
        if alpha == 0.0:
            return Step(0.0, -f0, calls["n"], calls["samples"], {**info, "failed": 1.0})
        return Step(alpha, -value, calls["n"], calls["samples"], info)

    def _armijo(self, f, f0, g0, alpha):
        older = None
        for _ in range(self.max_evaluations):
            value, _ = f(alpha)
            if value <= f0 + self.c1 * alpha * g0:
                return alpha, value
            if self.method == "halving":
                trial = alpha / 2
            elif older is None:  # quadratic through f(0), f'(0), f(alpha)
                trial = -g0 * alpha**2 / (2 * (value - f0 - g0 * alpha))
            else:  # cubic through f(0), f'(0) and the last two trials
                a0, v0 = older
                denominator = a0**2 * alpha**2 * (alpha - a0)
                r1, r0 = value - f0 - g0 * alpha, v0 - f0 - g0 * a0
                a = (a0**2 * r1 - alpha**2 * r0) / denominator
                b = (-(a0**3) * r1 + alpha**3 * r0) / denominator
                trial = (
                    -g0 / (2 * b)
                    if abs(a) < 1e-300
                    else (-b + math.sqrt(max(b * b - 3 * a * g0, 0.0))) / (3 * a)
                )
            if self.method != "halving":
                trial = (
                    min(max(trial, 0.1 * alpha), 0.5 * alpha) if math.isfinite(trial) else alpha / 2
                )
            older = (alpha, value)
            alpha = trial
        return 0.0, f0

    def _wolfe(self, f, f0, g0, alpha):
        previous_alpha, previous_value, previous_slope = 0.0, f0, g0
        for i in range(self.max_evaluations):
            value, slope = f(alpha, with_slope=True)
            if value > f0 + self.c1 * alpha * g0 or (i > 0 and value >= previous_value):
                return self._zoom(
                    f, f0, g0, previous_alpha, previous_value, previous_slope, alpha, value, slope
                )
            if abs(slope) <= -self.c2 * g0:
                return alpha, value
            if slope >= 0:
                return self._zoom(
                    f, f0, g0, alpha, value, slope, previous_alpha, previous_value, previous_slope
                )
            previous_alpha, previous_value, previous_slope = alpha, value, slope
            alpha = min(2 * alpha, self.max_step)
        return 0.0, f0

    def _zoom(self, f, f0, g0, lo, f_lo, g_lo, hi, f_hi, g_hi):
        for _ in range(self.max_evaluations):
            trial = _cubic_minimiser(lo, f_lo, g_lo, hi, f_hi, g_hi)
            low, high = min(lo, hi), max(lo, hi)
            margin = 0.1 * (high - low)
            if trial is None or not low + margin <= trial <= high - margin:
                trial = 0.5 * (lo + hi)
            value, slope = f(trial, with_slope=True)
            if value > f0 + self.c1 * trial * g0 or value >= f_lo:
                hi, f_hi, g_hi = trial, value, slope
            else:
                if abs(slope) <= -self.c2 * g0:
                    return trial, value
                if slope * (hi - lo) >= 0:
                    hi, f_hi, g_hi = lo, f_lo, g_lo
                lo, f_lo, g_lo = trial, value, slope
            if abs(hi - lo) < 1e-14 * max(1.0, abs(lo)):
                break
        return (lo, f_lo) if lo > 0 else (0.0, f0)
