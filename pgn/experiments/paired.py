"""Paired comparisons of two optimisers across the instances they shared (same problem, same start,
same random numbers): the tests the reports use to say whether one beat the other.

    sign_test(a, b)   exact two-sided binomial test on the signs of a - b; values may be inf
                      (an instance that never reached the target), ties dropped
    wilcoxon(a, b)    Wilcoxon signed-rank test on the pairs where both are finite and not tied
    holm(p)           Holm's step-down adjustment of a family of p-values
    family(pairs)     a family of paired comparisons at once: each pair's median difference
                      and interval, sign test and Wilcoxon, Holm across the family, the verdict
    paired_t(d)       mean of paired differences, its t interval and two-sided p (for log scores,
                      whose differences are near normal)
    sample_size(...)  the paired repetitions a t test needs to detect a difference (power)
    attainable(...)   the probability that a t interval's lower end clears a margin when the
                      true difference is 0, and seeds_to_attain(...) the pairs that make it likely

Ties: a pair is tied when |a - b| <= resolution (0 unless the caller says otherwise; both inf
tie). A deterministic outcome that two methods reach alike, e.g. the same optimum of an exact
objective, differs between them by rounding only (1e-15 in log U), and rounding is not a win.

Verdict rule (`verdict`), for "a is smaller (faster) than b" at level 0.05 after Holm within the
family: `supported` if the adjusted sign-test p < 0.05 and a wins more pairs than it loses; `not
supported` if the adjusted p < 0.05 and a loses more; `not testable at this n` if no outcome of
the pairs could reach p < 0.05 (5 or fewer untied pairs: 2 / 2^5 = 0.0625); otherwise
`inconclusive`. The sign test is
the primary test because times to a target are censored (inf) and far from normal; the Wilcoxon
p on the uncensored pairs is reported beside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats


@dataclass(frozen=True)
class SignTest:
    wins: int  # pairs where a < b
    losses: int  # pairs where a > b
    ties: int  # pairs where |a - b| <= resolution (both inf included)
    p: float  # two-sided exact binomial p-value on wins vs losses (1.0 with no untied pair)


def sign_test(a, b, resolution: float = 0.0) -> SignTest:
    """Paired sign test of a against b (n,), smaller is better, pairs within `resolution` tied;
    inf allowed, NaN is not."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"sign_test: need two vectors of one length, got {a.shape}, {b.shape}")
    if np.isnan(a).any() or np.isnan(b).any():
        raise ValueError("sign_test: NaN in the paired values (use inf for never)")
    if not resolution >= 0:
        raise ValueError(f"sign_test: resolution must be >= 0, got {resolution}")
    wins, losses = int((a < b - resolution).sum()), int((a > b + resolution).sum())
    ties = len(a) - wins - losses
    p = stats.binomtest(wins, wins + losses, 0.5).pvalue if wins + losses else 1.0
    return SignTest(wins, losses, ties, float(p))


def wilcoxon(a, b, resolution: float = 0.0) -> tuple[int, float]:
    """(n, two-sided p) of the signed-rank test on the pairs where both are finite and differ by
    more than `resolution`."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    with np.errstate(invalid="ignore"):
        keep = np.isfinite(a) & np.isfinite(b) & (np.abs(a - b) > resolution)
    if keep.sum() < 1:
        return 0, 1.0
    return int(keep.sum()), float(stats.wilcoxon(a[keep], b[keep]).pvalue)


def holm(pvalues) -> np.ndarray:
    """Holm-adjusted p-values (m,), in the input order: max over i <= rank of (m - i) p_(i)."""
    p = np.asarray(pvalues, dtype=float)
    order = np.argsort(p)
    scaled = np.minimum(1.0, (len(p) - np.arange(len(p))) * p[order])
    adjusted = np.empty_like(p)
    adjusted[order] = np.maximum.accumulate(scaled)
    return adjusted


NOT_TESTABLE = "not testable at this n"


def smallest_p(untied: int) -> float:
    """The smallest two-sided sign-test p that `untied` non-tied pairs can give: 2 / 2^untied."""
    return min(1.0, 2.0 * 0.5**untied)


def verdict(test: SignTest, adjusted_p: float, level: float = 0.05) -> str:
    if smallest_p(test.wins + test.losses) > level:
        return NOT_TESTABLE
    if adjusted_p < level and test.wins > test.losses:
        return "supported"
    if adjusted_p < level and test.losses > test.wins:
        return "not supported"
    return "inconclusive"


def verdict_mean(mean: float, adjusted_p: float, level: float = 0.05) -> str:
    """The verdict rule for a test of a mean difference (paired_t): as `verdict`, with the
    sign of the mean in place of wins against losses."""
    if adjusted_p < level and mean > 0:
        return "supported"
    if adjusted_p < level and mean < 0:
        return "not supported"
    return "inconclusive"


@dataclass(frozen=True)
class MedianInterval:
    median: float  # the sample median of the paired differences
    low: float  # the interval's ends: order statistics d_(k) and d_(n + 1 - k)
    high: float
    coverage: float  # its exact coverage, >= the level asked for (nan: n too small for it)


def median_interval(differences, level: float = 0.95) -> MedianInterval:
    """The distribution-free interval for the median of paired differences (n,) that inverts the
    sign test: [d_(k), d_(n+1-k)] with the largest k whose coverage 1 - 2 P(Bin(n, 1/2) < k) is at
    least `level`. Values may be +-inf. With n too small for that coverage (n < 6 at 95%) the ends
    are -inf and inf and the coverage nan."""
    d = np.sort(np.asarray(differences, dtype=float))
    if d.ndim != 1 or len(d) == 0 or np.isnan(d).any():
        raise ValueError(f"median_interval: need a non-empty vector without NaN, got {d}")
    n = len(d)
    k = 0
    while k + 1 <= n // 2 and 1 - 2 * stats.binom.cdf(k, n, 0.5) >= level:
        k += 1  # [d_(k+1), d_(n-k)] (1-based) still covers
    median = float(np.median(d)) if np.isfinite(d).all() else float(d[(n - 1) // 2])
    if k == 0:
        return MedianInterval(median, -np.inf, np.inf, float("nan"))
    return MedianInterval(
        median, float(d[k - 1]), float(d[n - k]), 1 - 2 * stats.binom.cdf(k - 1, n, 0.5)
    )


@dataclass(frozen=True)
class PairedT:
    mean: float  # the mean paired difference
    low: float  # its t interval at the level asked for
    high: float
    sd: float  # the differences' standard deviation (ddof 1)
    p: float  # two-sided p of "the mean difference is 0"


def paired_t(differences, level: float = 0.95) -> PairedT:
    """One-sample t on paired differences (n,), n >= 2, all finite."""
    d = np.asarray(differences, dtype=float)
    if d.ndim != 1 or len(d) < 2 or not np.isfinite(d).all():
        raise ValueError(f"paired_t: need at least 2 finite differences, got {d}")
    n, mean, sd = len(d), float(d.mean()), float(d.std(ddof=1))
    half = float(stats.t.ppf(0.5 + level / 2, n - 1)) * sd / n**0.5
    if sd > 0:
        p = float(stats.ttest_1samp(d, 0.0).pvalue)
    else:  # every difference equal: certain, unless they are all 0
        p = 1.0 if mean == 0 else 0.0
    return PairedT(mean, mean - half, mean + half, sd, p)


def sample_size(sd: float, delta: float, alpha: float = 0.05, power: float = 0.8) -> int:
    """The fewest pairs n >= 2 at which a two-sided paired t test at level alpha rejects a mean
    difference of 0 with probability >= power when the true mean is delta and the differences'
    standard deviation is sd (exact, by the noncentral t distribution)."""
    if not (sd > 0 and delta != 0 and 0 < alpha < 1 and 0 < power < 1):
        raise ValueError(
            f"sample_size: need sd > 0, delta != 0, alpha and power in (0, 1); got sd={sd}, "
            f"delta={delta}, alpha={alpha}, power={power}"
        )
    effect = abs(delta) / sd
    for n in range(2, 100_000):
        critical = stats.t.ppf(1 - alpha / 2, n - 1)
        shift = effect * n**0.5
        # the lower tail is at most alpha / 2 and negligible at large shifts, where scipy's
        # noncentral t returns NaN for it: counted as 0 there (power is then understated)
        lower = stats.nct.cdf(-critical, n - 1, shift)
        achieved = stats.nct.sf(critical, n - 1, shift) + (0.0 if np.isnan(lower) else lower)
        if achieved >= power:
            return n
    raise ValueError(f"sample_size: more than 100,000 pairs for effect {effect:.3g}")


def attainable(sd: float, margin: float, n: int, level: float = 0.95) -> float:
    """P(lower end of the level t interval of n paired differences > margin) when the
    differences are normal with mean 0 and standard deviation sd: with T = (mean - margin)
    sqrt(n) / s, noncentral t with n - 1 degrees of freedom and noncentrality -margin sqrt(n)
    / sd, the interval clears the margin iff T > t_{(1+level)/2, n-1}. How often a method
    exactly as good as its peer meets a non-inferiority target such as "lower end above -150"
    (sd 0: certain iff margin < 0)."""
    if not (sd >= 0 and n >= 2 and 0 < level < 1):
        raise ValueError(f"attainable: need sd >= 0, n >= 2, level in (0, 1); got sd={sd}, "
                         f"n={n}, level={level}")  # fmt: skip
    if sd == 0:
        return float(margin < 0)
    critical = stats.t.ppf(0.5 + level / 2, n - 1)
    return float(stats.nct.sf(critical, n - 1, -margin * n**0.5 / sd))


def seeds_to_attain(sd: float, margin: float, power: float = 0.8, level: float = 0.95) -> int:
    """The fewest pairs n >= 2 at which attainable(sd, margin, n, level) >= power (margin < 0)."""
    if not (margin < 0 and 0 < power < 1):
        raise ValueError(f"seeds_to_attain: need margin < 0 and power in (0, 1); got "
                         f"margin={margin}, power={power}")  # fmt: skip
    for n in range(2, 100_000):
        if attainable(sd, margin, n, level) >= power:
            return n
    raise ValueError(f"seeds_to_attain: more than 100,000 pairs for sd {sd:.3g}, margin {margin}")


@dataclass(frozen=True)
class Comparison:
    name: str  # what a was compared with
    differences: np.ndarray  # a - b (n,), a tie (0) where both are inf
    interval: MedianInterval  # of the differences
    sign: SignTest  # wins: pairs where a is better
    wilcoxon_n: int  # the pairs Wilcoxon used (both finite, not tied)
    wilcoxon_p: float
    holm_p: float  # the sign test's p, Holm-adjusted across the family
    verdict: str  # on "a is better" (`verdict`)


def family(pairs, higher: bool = True, resolution: float = 0.0) -> list[Comparison]:
    """Paired comparisons [(name, a (n,), b (n,))], a the reference's values and b the other's on
    the same instances; higher (or, higher=False, lower) values are better; values may be inf;
    pairs within `resolution` are ties."""
    found = []
    for name, a, b in pairs:
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        cost_a, cost_b = (-a, -b) if higher else (a, b)  # the tests count "smaller is better"
        with np.errstate(invalid="ignore"):
            differences = np.where(np.isnan(a - b), 0.0, a - b)
        sign = sign_test(cost_a, cost_b, resolution)
        found.append((name, differences, sign, wilcoxon(cost_a, cost_b, resolution)))
    adjusted = holm([f[2].p for f in found]) if found else []
    return [
        Comparison(name, d, median_interval(d), sign, *w, float(p), verdict(sign, p))
        for (name, d, sign, w), p in zip(found, adjusted, strict=True)
    ]
