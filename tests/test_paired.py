"""Paired tests against hand-computed cases."""

import math

import numpy as np
import pytest
from scipy import stats

from pgn.experiments.paired import (
    attainable,
    family,
    holm,
    paired_t,
    sample_size,
    seeds_to_attain,
    sign_test,
    verdict,
    wilcoxon,
)


def test_sign_test_counts_censored_pairs_and_matches_the_binomial():
    inf = math.inf
    a = [1, 2, 3, 4, 5, 6, 7, inf, 9, inf]
    b = [2, 3, 4, 5, 6, 7, 8, 1, inf, inf]  # a wins 8 (one against inf), loses 1, ties 1
    test = sign_test(a, b)
    assert (test.wins, test.losses, test.ties) == (8, 1, 1)
    assert test.p == pytest.approx(2 * (1 + 9) / 2**9)  # 2 P(X >= 8), X ~ Bin(9, 1/2)
    assert sign_test([1.0], [1.0]).p == 1.0
    with pytest.raises(ValueError, match="NaN"):
        sign_test([np.nan], [1.0])


def test_wilcoxon_uses_the_finite_untied_pairs():
    a = np.array([1.0, 2.5, 3.0, 4.0, 7.0, math.inf, 5.0])
    b = np.array([2.0, 2.0, 4.5, 6.0, 9.5, 3.0, 5.0])
    n, p = wilcoxon(a, b)
    assert n == 5 and p == pytest.approx(stats.wilcoxon(a[:5], b[:5]).pvalue)
    assert wilcoxon([math.inf], [1.0]) == (0, 1.0)


def test_pairs_within_the_resolution_tie_in_both_tests_and_in_a_family():
    """Two methods that reach one optimum differ by rounding: with a resolution those pairs tie
    (and leave Wilcoxon), without one they count as wins and losses."""
    optimum = np.log(np.linspace(2.0, 3.0, 8))
    a = np.concatenate([optimum + 1e-15 * (-1) ** np.arange(8), [1.0, 2.0]])
    b = np.concatenate([optimum, [0.5, 2.5]])
    assert (sign_test(-a, -b).wins, sign_test(-a, -b).losses) == (5, 5)
    tied = sign_test(-a, -b, resolution=1e-9)
    assert (tied.wins, tied.losses, tied.ties) == (1, 1, 8)
    assert wilcoxon(a, b, resolution=1e-9)[0] == 2 and wilcoxon(a, b)[0] == 10
    (c,) = family([("b", a, b)], higher=True, resolution=1e-9)
    assert (c.sign.wins, c.sign.losses, c.sign.ties, c.wilcoxon_n) == (1, 1, 8, 2)
    assert sign_test([1.0, math.inf], [1.0 + 1e-12, math.inf], resolution=1e-9).ties == 2
    with pytest.raises(ValueError, match="resolution must be >= 0, got -1"):
        sign_test([1.0], [2.0], resolution=-1)


def test_holm_adjusts_step_down_in_input_order():
    np.testing.assert_allclose(holm([0.01, 0.04, 0.03]), [0.03, 0.06, 0.06])
    np.testing.assert_allclose(holm([0.5, 0.001]), [0.5, 0.002])
    np.testing.assert_allclose(holm([0.9, 0.8]), [1.0, 1.0])


def test_verdicts():
    win, loss = sign_test(range(10), range(1, 11)), sign_test(range(1, 11), range(10))
    assert verdict(win, win.p) == "supported" and verdict(loss, loss.p) == "not supported"
    assert verdict(win, 0.2) == "inconclusive"


def test_median_interval_inverts_the_sign_test():
    """The textbook ranks: n = 10 gives [d_(2), d_(9)] (coverage 1 - 2 * 11/1024), n = 50 gives
    [d_(18), d_(33)]; below 6 pairs no interval reaches 95%."""
    from pgn.experiments.paired import median_interval

    ten = median_interval(np.arange(10.0)[::-1])
    assert (ten.low, ten.high) == (1.0, 8.0) and ten.median == 4.5
    assert ten.coverage == pytest.approx(1 - 2 * 11 / 1024)
    fifty = median_interval(np.arange(50.0))
    assert (fifty.low, fifty.high) == (17.0, 32.0)
    assert fifty.coverage == pytest.approx(1 - 2 * stats.binom.cdf(17, 50, 0.5))
    assert fifty.coverage >= 0.95 > 1 - 2 * stats.binom.cdf(18, 50, 0.5)
    five = median_interval([1.0, 2, 3, 4, 5])
    assert math.isinf(five.low) and math.isinf(five.high) and math.isnan(five.coverage)
    censored = median_interval([-math.inf] * 7 + [1.0])
    assert censored.median == -math.inf and censored.high == 1.0


def test_paired_t_matches_scipy_and_its_interval_covers_at_the_level():
    d = np.array([0.3, -0.1, 0.8, 0.5, 0.2, 0.9, -0.4, 0.6])
    result = paired_t(d)
    assert result.p == pytest.approx(stats.ttest_1samp(d, 0.0).pvalue, rel=1e-12)
    low, high = stats.t.interval(0.95, len(d) - 1, loc=d.mean(), scale=stats.sem(d))
    assert (result.low, result.high) == pytest.approx((low, high), rel=1e-12)
    assert paired_t([2.0, 2.0, 2.0]).p == 0.0 and paired_t([0.0, 0.0]).p == 1.0
    with pytest.raises(ValueError, match="at least 2 finite differences"):
        paired_t([1.0, np.inf])


@pytest.mark.parametrize(("effect", "pairs"), [(1.0, 10), (0.5, 34), (0.2, 199)])
def test_sample_size_matches_the_tabulated_paired_t_power(effect, pairs):
    """Cohen's (1988) paired-t sample sizes at alpha 0.05 two-sided, power 0.8 (as G*Power
    gives them): d = 1, 0.5, 0.2 need 10, 34 and 199 pairs."""
    assert sample_size(2.0, 2.0 * effect) == pairs
    assert sample_size(1.0, effect, power=0.8) > sample_size(1.0, effect, power=0.5)
    with pytest.raises(ValueError, match="sd=0"):
        sample_size(0.0, 1.0)


def test_sample_size_falls_as_the_effect_grows_even_where_scipys_tail_is_nan():
    """At alpha 0.05 / 3 a log-2 difference with sd 0.124 (effect 5.6) needs 4 pairs; scipy's
    noncentral t gives NaN for the negligible lower tail there, which once made it 9."""
    sizes = [sample_size(1.0, effect, alpha=0.05 / 3) for effect in np.linspace(0.3, 8, 40)]
    assert all(a >= b for a, b in zip(sizes, sizes[1:], strict=False))
    assert sample_size(0.124, math.log(2), alpha=0.05 / 3) == 4


@pytest.mark.parametrize(
    ("sd", "margin", "n"), [(344.0, -150.0, 10), (1.0, -0.5, 6), (3.0, -4.0, 4)]
)
def test_attainable_is_how_often_paired_ts_lower_end_clears_the_margin(sd, margin, n):
    """Against a simulation of n normal differences of mean 0 (200,000 repetitions: s.e. at
    most 0.0012): the t quantile (not the normal's) and sd in the noncentrality both matter."""
    rng = np.random.default_rng(7)
    d = rng.normal(0.0, sd, (200_000, n))
    lower = d.mean(1) - stats.t.ppf(0.975, n - 1) * d.std(1, ddof=1) / n**0.5
    assert abs(attainable(sd, margin, n) - (lower > margin).mean()) < 0.005


def test_seeds_to_attain_is_the_first_n_that_reaches_the_power():
    n = seeds_to_attain(344.0, -150.0)
    assert attainable(344.0, -150.0, n) >= 0.8 > attainable(344.0, -150.0, n - 1)
    assert attainable(0.0, -25.0, 10) == 1.0 and attainable(0.0, 0.0, 10) == 0.0
    assert seeds_to_attain(0.0, -25.0) == 2
    with pytest.raises(ValueError, match="margin=0.0"):
        seeds_to_attain(1.0, 0.0)
    with pytest.raises(ValueError, match="sd=-1"):
        attainable(-1.0, -1.0, 10)


def test_a_family_pairs_each_comparison_and_adjusts_across_them():
    """Two comparisons of 8 pairs, lower is better: a beats b on the 7 finite pairs (sign p
    2/128) and ties the inf one, whose difference counts as 0; a beats c on 4 and loses 3; Holm
    doubles the smaller p."""
    a = np.array([1.0, 2, 3, 4, 5, 6, 7, np.inf])
    b = a + 1
    b[-1] = np.inf
    b[:7] += np.arange(7)  # a better on the 7 finite pairs; the inf pair ties
    c = a + np.array([1, -1, 1, -1, 1, -1, 1, 0])
    first, second = family([("b", a, b), ("c", a, c)], higher=False)
    assert (first.sign.wins, first.sign.losses, first.sign.ties) == (7, 0, 1)
    assert first.differences[-1] == 0 and first.holm_p == pytest.approx(2 * 2 / 128)
    assert first.verdict == "supported" and second.verdict == "inconclusive"
    assert second.holm_p == 1.0 and first.wilcoxon_n == 7
