"""Censored time-to-target statistics against scipy's own exact tests and hand-computed cases."""

import numpy as np
import pytest
from scipy import stats

from pgn.experiments import time_to_target as ttt


@pytest.mark.parametrize("k, n", [(0, 8), (3, 8), (8, 8), (1, 1), (17, 50)])
def test_clopper_pearson_is_scipys_exact_binomial_interval(k, n):
    reference = stats.binomtest(k, n).proportion_ci(0.95, method="exact")
    found = ttt.clopper_pearson(k, n)
    assert found.value == k / n
    assert found.low == pytest.approx(reference.low, abs=1e-12)
    assert found.high == pytest.approx(reference.high, abs=1e-12)


def test_clopper_pearson_names_a_bad_count():
    with pytest.raises(ValueError, match="k=9, n=8"):
        ttt.clopper_pearson(9, 8)


@pytest.mark.parametrize("b, c", [(6, 0), (5, 2), (0, 0), (3, 3), (1, 9)])
def test_mcnemar_is_the_exact_binomial_test_on_the_discordant_pairs(b, c):
    expected = 1.0 if b + c == 0 else stats.binomtest(b, b + c, 0.5).pvalue
    assert ttt.mcnemar(b, c) == pytest.approx(expected, rel=1e-12)


def test_kaplan_meier_median_by_hand():
    """8 runs, reached at 3, 5, 8, 10, censored at 5, 10, 10, 12: S = 7/8, 7/8 * 5/6 = 0.729, then
    0.729 * 3/4 = 0.547 at 8 and 0.547 * 2/3 = 0.365 at 10, so the median is 10; the log-log band
    holds 1/2 from the first time (its lower end 0.387 at t = 3) and never drops below it."""
    t = np.array([3, 5, 5, 8, 10, 10, 10, 12.0])
    e = np.array([1, 1, 0, 1, 0, 1, 0, 0], dtype=bool)
    assert ttt.kaplan_meier_median(t, e) == ttt.Median(10.0, 3.0, None)
    everyone = ttt.kaplan_meier_median(np.arange(1.0, 11.0), np.ones(10, dtype=bool))
    assert everyone.value == 5.0  # the smallest t with S(t) <= 1/2: S(5) = 0.5
    assert ttt.kaplan_meier_median(t, np.zeros(8, dtype=bool)) == ttt.Median(None, None, None)


def test_a_censored_run_is_not_read_as_a_reached_one():
    """Censoring the two slow runs (never reached) leaves S above 1/2 until 8, not at 5."""
    t = np.array([1.0, 2, 3, 4, 100, 100])
    reached = ttt.kaplan_meier_median(t, np.ones(6, dtype=bool))
    censored = ttt.kaplan_meier_median(t, np.array([1, 1, 1, 1, 0, 0], dtype=bool))
    assert reached.value == 3.0 and censored.value == 3.0
    assert censored.high is None and reached.high == 100.0


def test_geometric_ratio_of_one_plus_iterations():
    e = ttt.geometric_ratio([4, 9, 19], [9, 19, 39])  # 5/10, 10/20, 20/40: exactly 1/2
    assert e.value == pytest.approx(0.5) and e.low == pytest.approx(0.5)
    assert ttt.geometric_ratio([0, 0], [0, 1]).value == pytest.approx(np.sqrt(0.5))
    assert ttt.geometric_ratio([3], [4]) is None


def test_paired_win_probability():
    e = ttt.paired_win(7, 1)
    assert e.value == 0.875 and e == ttt.clopper_pearson(7, 8)
    assert ttt.paired_win(0, 0) is None
