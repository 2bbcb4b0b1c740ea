"""Step rules: schedules, the common-random-numbers step set, and the Armijo line search."""

import pytest
import torch

from pgn.statistics import Direction
from pgn.steps import Evaluation, Fixed, InverseSqrt, LinearAnneal, LineSearch, StepSet

f64 = torch.float64


def direction(vector, gradient):
    vector = torch.tensor(vector, dtype=f64)
    return Direction(vector, float(torch.tensor(gradient, dtype=f64) @ vector), "test")


def test_schedules():
    d = direction([1.0], [1.0])
    assert Fixed(0.3)(None, d, None, iteration=7).size == 0.3
    assert InverseSqrt(2.0)(None, d, None, iteration=4).size == pytest.approx(1.0)
    anneal = LinearAnneal(24.0, 10)
    sizes = [anneal(None, d, None, iteration=k).size for k in (1, 5, 10, 12)]
    assert sizes == pytest.approx([0.9 * 24 + 0.1, 0.5 * 24 + 0.5, 1.0, 1.0])


def test_step_set_uses_one_seed_and_a_unit_direction():
    calls = []

    def evaluate(params, seed):
        calls.append((params.clone(), seed))
        return Evaluation(-((params - 3.0) ** 2).sum().item(), 10)

    rule = StepSet((0.5, 1.0, 2.0, 4.0))
    d = direction([0.0, 10.0], [0.0, 1.0])
    step = rule(torch.tensor([0.0, 0.0], dtype=f64), d, evaluate, iteration=1, seed=77)
    assert {seed for _, seed in calls} == {77} and len(calls) == 4
    torch.testing.assert_close(calls[1][0], torch.tensor([0.0, 1.0], dtype=f64))
    assert step.info["unit_step"] == 2.0 and step.size == pytest.approx(0.2)
    assert step.samples == 40
    with pytest.raises(ValueError, match="line-search seed"):
        rule(torch.zeros(2, dtype=f64), d, evaluate, iteration=1, seed=None)


def known(params, seed=None):
    """U(w) = -log cosh-like quartic bowl: smooth, not quadratic, maximum at (1, -2)."""
    x = params - torch.tensor([1.0, -2.0], dtype=f64)
    value = -(x[0] ** 4 + 3 * x[1] ** 2 + x[0] ** 2 * x[1] ** 2)
    gradient = -torch.stack([4 * x[0] ** 3 + 2 * x[0] * x[1] ** 2, 6 * x[1] + 2 * x[0] ** 2 * x[1]])
    return Evaluation(value.item(), 0, gradient)


START = torch.tensor([3.0, 1.0], dtype=f64)


def ascent(params=START):
    g = known(params).gradient
    return direction(g.tolist(), g.tolist())


@pytest.mark.parametrize("method", ["halving", "interpolation", "wolfe"])
@pytest.mark.parametrize("initial", [1.0, 1e-4, 0.5])
def test_line_searches_satisfy_their_conditions(method, initial):
    d = ascent()
    rule = LineSearch(method=method, initial=initial, c1=1e-4, c2=0.9)
    step = rule(START, d, known, iteration=1)
    assert step.size > 0 and "failed" not in step.info
    phi0, phi = known(START).score, known(START + step.size * d.vector)
    assert phi.score >= phi0 + 1e-4 * step.size * d.slope  # Armijo (sufficient increase)
    assert step.objective == pytest.approx(phi.score)
    if method == "wolfe":
        assert abs((phi.gradient @ d.vector).item()) <= 0.9 * d.slope  # strong curvature


def test_interpolation_needs_fewer_evaluations_than_halving_from_a_long_step():
    d = ascent()
    halving = LineSearch(method="halving", initial=1.0)(START, d, known, iteration=1)
    interpolated = LineSearch(method="interpolation", initial=1.0)(START, d, known, iteration=1)
    assert interpolated.evaluations < halving.evaluations


def test_first_trial_steps():
    d = ascent()
    double = LineSearch(initialisation="double")
    assert double._first_trial({"size": 0.01, "start": -5.0}, -4.0, d.slope) == pytest.approx(0.02)
    quadratic = LineSearch(initialisation="quadratic")
    guess = quadratic._first_trial({"size": 0.01, "start": -5.0}, -4.0, 2.0)
    assert guess == pytest.approx(2 * (-4.0 + 5.0) / 2.0)
    assert quadratic._first_trial(None, -4.0, 2.0) == 1.0
    # a previous step from a rule that recorded no start value falls back to doubling
    assert quadratic._first_trial({"size": 0.01, "start": None}, -4.0, 2.0) == pytest.approx(0.02)


def test_line_search_refuses_a_descent_direction():
    rule = LineSearch()
    step = rule(torch.zeros(1, dtype=f64), direction([1.0], [-1.0]), None, iteration=1)
    assert step.size == 0.0 and step.info["ascent"] == 0.0


def test_wolfe_without_gradients_is_named():
    def no_gradient(params, seed=None):
        return Evaluation(known(params).score)

    with pytest.raises(ValueError, match="needs evaluate\\(\\) to give gradients"):
        LineSearch(method="wolfe")(START, ascent(), no_gradient, iteration=1)


def test_bad_step_arguments_are_named():
    with pytest.raises(ValueError, match="alpha must be > 0, got 0"):
        Fixed(0)
    with pytest.raises(ValueError, match=r"need 0 < c1 < c2 < 1, got c1=2"):
        LineSearch(c1=2)
    with pytest.raises(ValueError, match="method must be one of"):
        LineSearch(method="golden")
    with pytest.raises(ValueError, match="candidates must be positive"):
        StepSet((1.0, -1.0))
