"""Step rules: schedules, the common-random-numbers step set, and the Armijo line search."""

import pytest
import torch

from pgn.statistics import Direction
from pgn.steps import Backtracking, Evaluation, Fixed, InverseSqrt, LinearAnneal, StepSet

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


def test_backtracking_satisfies_armijo_on_a_quadratic():
    def evaluate(params, seed=None):
        return Evaluation(-(params**2).sum().item() * 5)

    def value(params):
        return evaluate(params).score

    params = torch.tensor([1.0, -2.0], dtype=f64)
    gradient = -10 * params
    rule = Backtracking(initial=1.0, c1=1e-4)
    step = rule(params, direction(gradient.tolist(), gradient.tolist()), evaluate, iteration=1)
    d = gradient
    assert step.size > 0 and step.info["halvings"] >= 1
    slope = (gradient @ d).item()
    assert value(params + step.size * d) >= value(params) + 1e-4 * step.size * slope
    # and the step before it (twice as long) did not
    assert value(params + 2 * step.size * d) < value(params) + 2e-4 * step.size * slope
    grown = rule(
        params, direction(d.tolist(), gradient.tolist()), evaluate, iteration=2, previous=0.01
    )
    assert grown.size == pytest.approx(0.02)


def test_backtracking_refuses_a_descent_direction():
    step = Backtracking()(torch.zeros(1, dtype=f64), direction([1.0], [-1.0]), None, iteration=1)
    assert step.size == 0.0 and step.info["ascent"] == 0.0


def test_bad_step_arguments_are_named():
    with pytest.raises(ValueError, match="alpha must be > 0, got 0"):
        Fixed(0)
    with pytest.raises(ValueError, match=r"c1 must lie in \(0, 1\), got 2"):
        Backtracking(c1=2)
    with pytest.raises(ValueError, match="candidates must be positive"):
        StepSet((1.0, -1.0))
