"""Statistics of a time to a target that some runs never reach (right-censored at the budget).

A run's time is t (iterations, or seconds) when it reached the target, and it is censored at the
budget T when it did not (a run that stopped early keeps its last value up to T, so it is censored
there too). Nothing here prints or returns an infinite estimate:

    clopper_pearson(k, n)          exact interval of a share k / n
    mcnemar(b, c)                  exact two-sided McNemar p on the discordant pairs: b where only
                                   the first reached, c where only the second did; 2 P(Bin(b+c,
                                   1/2) <= min(b, c)), capped at 1
    kaplan_meier_median(t, event)  the median time with its Brookmeyer-Crowley interval (log-log
                                   Greenwood band of S(t)); None where S never falls to 1/2
    geometric_ratio(ta, tb)        exp(mean log((1 + ta) / (1 + tb))) with its t interval, on the
                                   pairs where both reached (1 + t: a run may reach at iteration 0)
    paired_win(sign_test)          the paired win probability wins / (wins + losses) with its
                                   Clopper-Pearson interval: what the sign test tests against 1/2
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy import stats


@dataclass(frozen=True)
class Estimate:
    value: float
    low: float
    high: float


def clopper_pearson(k: int, n: int, level: float = 0.95) -> Estimate:
    """k successes of n (n >= 1): k / n and its exact (Clopper-Pearson) interval."""
    if not 0 <= k <= n or n < 1:
        raise ValueError(f"clopper_pearson: need 0 <= k <= n, n >= 1; got k={k}, n={n}")
    tail = (1 - level) / 2
    low = 0.0 if k == 0 else float(stats.beta.ppf(tail, k, n - k + 1))
    high = 1.0 if k == n else float(stats.beta.ppf(1 - tail, k + 1, n - k))
    return Estimate(k / n, low, high)


def mcnemar(b: int, c: int) -> float:
    """Exact two-sided McNemar p: b pairs where only the first reached, c where only the second."""
    if b < 0 or c < 0:
        raise ValueError(f"mcnemar: counts must be >= 0, got b={b}, c={c}")
    if b + c == 0:
        return 1.0
    return float(min(1.0, 2 * stats.binom.cdf(min(b, c), b + c, 0.5)))


@dataclass(frozen=True)
class Median:
    value: float | None  # the smallest time with S <= 1/2; None if S stays above 1/2
    low: float | None  # the interval's ends, None where they are not reached
    high: float | None


def kaplan_meier_median(times, events, level: float = 0.95) -> Median:
    """The Kaplan-Meier median of times (n,) with events (n,) (True where reached, False where
    censored) and its Brookmeyer-Crowley interval: the times whose log-log Greenwood band of S(t)
    holds 1/2 (low: the first time the band's lower end is <= 1/2; high: the first its upper end
    is). S and its band are scipy.stats.ecdf's."""
    t, e = np.asarray(times, dtype=float), np.asarray(events, dtype=bool)
    if t.ndim != 1 or t.shape != e.shape or len(t) == 0 or not np.isfinite(t).all():
        raise ValueError(f"kaplan_meier_median: need finite times, events alike, got {t}, {e}")
    if not e.any():
        return Median(None, None, None)
    sf = stats.ecdf(stats.CensoredData(uncensored=t[e], right=t[~e])).sf
    with warnings.catch_warnings():  # the band is undefined where S = 0: read as 0 below
        warnings.simplefilter("ignore", RuntimeWarning)
        band = sf.confidence_interval(level, method="log-log")
    u = sf.quantiles

    def first(curve):
        hits = np.nonzero(np.nan_to_num(curve, nan=0.0) <= 0.5)[0]
        return float(u[hits[0]]) if hits.size else None

    return Median(
        first(sf.probabilities), first(band.low.probabilities), first(band.high.probabilities)
    )


def geometric_ratio(a, b, level: float = 0.95) -> Estimate | None:
    """exp(mean log((1 + a) / (1 + b))) over pairs (n,) where both reached, with its t interval;
    None below 2 pairs."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if len(a) < 2:
        return None
    d = np.log1p(a) - np.log1p(b)
    mean, sd = float(d.mean()), float(d.std(ddof=1))
    half = float(stats.t.ppf(0.5 + level / 2, len(d) - 1)) * sd / len(d) ** 0.5
    return Estimate(float(np.exp(mean)), float(np.exp(mean - half)), float(np.exp(mean + half)))


def paired_win(wins: int, losses: int, level: float = 0.95) -> Estimate | None:
    """wins / (wins + losses) with its Clopper-Pearson interval; None with no untied pair."""
    return clopper_pearson(wins, wins + losses, level) if wins + losses else None
