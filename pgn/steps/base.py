"""The step-rule interface.

A step rule picks alpha for the update w + alpha p. It is called as
    rule(params, direction, evaluate, iteration=k, previous=alpha_{k-1}, seed=s, start=U) -> Step
with k = 1, 2, ..., `evaluate(params, seed) -> Evaluation` the objective and the samples it drew,
s the iteration's step-search seed (common random numbers; a deterministic objective ignores it)
and U the objective at params where the caller knows it exactly (else None; a line search then
evaluates it). A rule may declare `needs`, the Statistics fields it reads besides the direction
(pgn.core.statistics.needs); the trainer then passes them too (kl_radius: metric=v -> G v, the
Fisher of the iteration's estimate). Rules hold no state;
whatever carries over between iterations (`previous`) lives in the trainer's checkpoint.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import torch

from pgn.core.standard_error import mean_and_stderr


class Evaluation(NamedTuple):
    """An objective value, the state-action samples drawn to get it (0 when exact), its
    gradient (d,) where the task can give it (deterministic tasks; strong Wolfe needs it), and
    the standard error of the score (0 when exact; sampled; None when the task gives none)."""

    score: float
    samples: int = 0
    gradient: torch.Tensor | None = None
    stderr: float | None = None


def sampled(values, samples: int) -> Evaluation:
    """The Evaluation of a score that averages the (n,) per-episode values (numpy or torch): their
    mean, the samples drawn, and the mean's standard error sd (ddof 1) / sqrt(n) (nan if n < 2)."""
    _, stderr = mean_and_stderr(np.asarray(values, dtype=np.float64).reshape(-1))
    return Evaluation(float(values.mean()), samples, stderr=stderr)


Evaluate = Callable[[torch.Tensor, "int | None"], Evaluation]


@dataclass(frozen=True)
class Step:
    """size: alpha applied to direction.vector; objective: the score at the new point if the
    rule evaluated it (else None); evaluations: objective calls made; samples: samples those
    calls drew; info: diagnostics (floats); reason: why a search stopped ("" for rules that do
    not search)."""

    size: float
    objective: float | None = None
    evaluations: int = 0
    samples: int = 0
    info: dict = field(default_factory=dict)
    reason: str = ""
