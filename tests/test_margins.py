"""TOST and the non-inferiority margin (pgn.experiments.margins) against hand computations."""

import pytest
from scipy import stats

from pgn.experiments.margins import equivalence, non_inferiority

D = [10.0, -20.0, 5.0, 15.0, -10.0]  # mean 0, s.d. sqrt(212.5) = 14.577


def test_tost_is_the_90_percent_interval_against_the_margin():
    half = stats.t.ppf(0.95, 4) * 212.5**0.5 / 5**0.5  # 13.898: the 90% interval's half-width
    inside = equivalence(D, 14.0)
    assert (inside.low, inside.high) == pytest.approx((-half, half), rel=1e-12)
    assert inside.verdict == "equivalent"
    assert equivalence(D, 13.8).verdict == "inconclusive"  # the interval pokes out
    shifted = [d + 100 for d in D]
    assert equivalence(shifted, 50.0).verdict == "not equivalent"
    with pytest.raises(ValueError, match="margin must be > 0"):
        equivalence(D, 0.0)


def test_non_inferiority_reads_the_95_percent_lower_end():
    half = stats.t.ppf(0.975, 4) * 212.5**0.5 / 5**0.5  # 18.100
    assert non_inferiority(D, 18.2).verdict == "met"
    result = non_inferiority(D, 18.0)
    assert result.verdict == "not met" and result.low == pytest.approx(-half, rel=1e-12)
