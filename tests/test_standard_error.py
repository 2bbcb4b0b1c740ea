"""pgn.core.standard_error: the one mean and standard error, against the textbook formula."""

import math

import numpy as np
import pytest
import torch

from pgn.core.standard_error import mean_and_stderr, plus_minus


def test_the_standard_error_is_the_sample_deviation_over_root_n():
    values = [1.0, 2.0, 4.0, 9.0]
    mean = sum(values) / 4
    s = math.sqrt(sum((v - mean) ** 2 for v in values) / 3)  # n - 1: not the population's n
    got = mean_and_stderr(values)
    assert isinstance(got[0], float) and isinstance(got[1], float)
    assert got == pytest.approx((mean, s / 2), rel=1e-15)
    tensor = mean_and_stderr(torch.tensor(values, dtype=torch.float64))
    assert [t.item() for t in tensor] == pytest.approx([mean, s / 2], rel=1e-15)


def test_along_an_axis_and_for_one_sample():
    curves = np.array([[0.0, 1.0, 2.0], [2.0, 3.0, 6.0]])
    mean, spread = mean_and_stderr(curves)
    assert mean.tolist() == [1.0, 2.0, 4.0]
    assert spread == pytest.approx([1.0, 1.0, 2.0])  # s = sqrt(2) |a - b| / 2, / sqrt(2)
    assert math.isnan(mean_and_stderr([3.0])[1])
    assert mean_and_stderr(curves[:1], single=0.0)[1].tolist() == [0.0, 0.0, 0.0]
    assert torch.isnan(mean_and_stderr(torch.ones(1, 2))[1]).all()


def test_a_single_samples_mean_is_shown_without_a_spread():
    assert plus_minus(*mean_and_stderr([1.0, 3.0])) == "2.0 ± 1.0"
    assert plus_minus(*mean_and_stderr([-137.7]), "+.1f") == "-137.7"
