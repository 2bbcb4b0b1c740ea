"""A paired difference against a margin m > 0 (docs/preregistration/mujoco_1m.yaml): d_s the
differences of final return over shared seeds, n >= 2, their mean with a paired t interval.

    equivalence(d, m, alpha)        two one-sided t tests (Schuirmann 1987): the (1 - 2 alpha)
                                    interval inside (-m, m) is "equivalent", wholly outside it
                                    "not equivalent", anything else "inconclusive"
    non_inferiority(d, m, level)    the two-sided `level` interval's lower end above -m: "met",
                                    else "not met"
"""

from __future__ import annotations

from dataclasses import dataclass

from pgn.experiments.paired import paired_t


@dataclass(frozen=True)
class Margin:
    mean: float
    low: float
    high: float
    margin: float
    verdict: str


def _checked(margin: float) -> float:
    if not margin > 0:
        raise ValueError(f"margins: the margin must be > 0, got {margin}")
    return float(margin)


def equivalence(differences, margin: float, alpha: float = 0.05) -> Margin:
    """TOST at level alpha: the 1 - 2 alpha t interval of the mean difference against (-m, m)."""
    m = _checked(margin)
    t = paired_t(differences, 1 - 2 * alpha)
    if -m < t.low and t.high < m:
        verdict = "equivalent"
    elif t.high <= -m or t.low >= m:
        verdict = "not equivalent"
    else:
        verdict = "inconclusive"
    return Margin(t.mean, t.low, t.high, m, verdict)


def non_inferiority(differences, margin: float, level: float = 0.95) -> Margin:
    """The two-sided `level` t interval's lower end against -m."""
    m = _checked(margin)
    t = paired_t(differences, level)
    return Margin(t.mean, t.low, t.high, m, "met" if t.low > -m else "not met")
