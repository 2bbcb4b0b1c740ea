"""Step rules: schedules, the common-random-numbers step set, and the line searches."""

import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from pgn.core.statistics import Direction
from pgn.steps import Evaluation, Fixed, InverseSqrt, LinearAnneal, LineSearch, StepSet
from pgn.steps.base import sampled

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
    # the whole curve is kept: U(0, alpha) = -9 - (alpha - 3)^2, best inside the set
    assert [step.info[f"score/{a:g}"] for a in (0.5, 1.0, 2.0, 4.0)] == [
        -15.25,
        -13.0,
        -10.0,
        -10.0,
    ]
    assert step.info["at_edge"] == 0.0
    short = StepSet((0.5, 1.0))(torch.zeros(2, dtype=f64), d, evaluate, iteration=1, seed=7)
    assert short.info["unit_step"] == 1.0 and short.info["at_edge"] == 1.0
    with pytest.raises(ValueError, match="line-search seed"):
        rule(torch.zeros(2, dtype=f64), d, evaluate, iteration=1, seed=None)


def test_a_tolerance_takes_the_smallest_step_within_its_standard_errors_of_the_best():
    """Scores 10, 14, 15, 16 (s.e. 1.5 each): the best is alpha = 4; within 1 s.e. (>= 14.5)
    the smallest is 2, within 2 s.e. (>= 13) it is 1, and without a tolerance the best stands.
    An evaluation with no standard error is refused by name."""
    table = {0.5: 10.0, 1.0: 14.0, 2.0: 15.0, 4.0: 16.0}

    def evaluate(params, seed):
        return Evaluation(table[round(params[1].item(), 6)], 5, stderr=1.5)

    d, start = direction([0.0, 10.0], [0.0, 1.0]), torch.zeros(2, dtype=f64)
    chosen = {
        z: StepSet(tuple(table), z)(start, d, evaluate, iteration=1, seed=3).info
        for z in (0.0, 1.0, 2.0)
    }
    assert [chosen[z]["unit_step"] for z in (0.0, 1.0, 2.0)] == [4.0, 2.0, 1.0]
    assert chosen[1.0]["argmax_step"] == 4.0 and chosen[1.0]["stderr"] == 1.5
    assert "argmax_step" not in chosen[0.0]  # the paper's rule, its diagnostics unchanged
    assert chosen[2.0]["at_edge"] == 0.0
    step = StepSet(tuple(table), 1.0)(start, d, evaluate, iteration=1, seed=3)
    assert step.objective == 15.0 and step.size == pytest.approx(0.2)
    bare = lambda params, seed: Evaluation(1.0, 5)  # noqa: E731
    with pytest.raises(ValueError, match=r"tolerance=1.0 needs the score's standard error.*None"):
        StepSet(tuple(table), 1.0)(start, d, bare, iteration=1, seed=3)
    with pytest.raises(ValueError, match="tolerance must be finite and >= 0, got -1"):
        StepSet((1.0,), -1.0)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-100, 100), min_size=1, max_size=6),
    st.floats(0.01, 10),
    st.floats(0, 3),
    st.floats(0, 3),
)
def test_a_larger_tolerance_never_takes_a_longer_step(scores, stderr, z1, z2):
    """On any scores of sorted candidates: z = 0 is the best score's step, and the step taken
    shrinks (weakly) as the tolerance grows, never below the smallest candidate."""
    candidates = tuple(2.0**i for i in range(len(scores)))
    table = dict(zip(candidates, scores, strict=True))

    def evaluate(params, seed):
        return Evaluation(table[min(candidates, key=lambda a: abs(a - params[1].item()))], 1,
                          stderr=stderr)  # fmt: skip

    d, start = direction([0.0, 1.0], [0.0, 1.0]), torch.zeros(2, dtype=f64)
    taken = {z: StepSet(candidates, z)(start, d, evaluate, iteration=1, seed=0).info["unit_step"]
             for z in (0.0, min(z1, z2), max(z1, z2))}  # fmt: skip
    assert taken[0.0] == candidates[scores.index(max(scores))]
    assert candidates[0] <= taken[max(z1, z2)] <= taken[min(z1, z2)] <= taken[0.0]


@pytest.mark.parametrize("kind", ["numpy", "torch"])
def test_a_sampled_score_is_the_mean_with_its_standard_error(kind):
    values = [3.0, 7.0, 1.0, 9.0, 10.0]  # mean 6 (median 7), sd sqrt(15)
    array = np.array(values) if kind == "numpy" else torch.tensor(values, dtype=f64)
    evaluation = sampled(array, 40)
    assert evaluation.score == 6.0 and evaluation.samples == 40
    assert evaluation.stderr == pytest.approx(math.sqrt(15.0 / 5.0), rel=1e-14)
    assert math.isnan(sampled(array[:1], 8).stderr)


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


ALL_METHODS = ["halving", "interpolation", "cubic", "bisection", "wolfe"]


@pytest.mark.parametrize("method", ALL_METHODS)
@pytest.mark.parametrize("initial", [1.0, 1e-4, 0.5])
def test_line_searches_satisfy_their_conditions(method, initial):
    d = ascent()
    rule = LineSearch(method=method, initial=initial, c1=1e-4, c2=0.9)
    step = rule(START, d, known, iteration=1)
    assert step.size > 0 and step.reason in ("armijo", "wolfe")
    phi0, phi = known(START).score, known(START + step.size * d.vector)
    assert phi.score >= phi0 + 1e-4 * step.size * d.slope  # Armijo (sufficient increase)
    assert step.objective == pytest.approx(phi.score)
    if method in ("bisection", "wolfe"):
        assert step.reason == "wolfe"
        assert abs((phi.gradient @ d.vector).item()) <= 0.9 * d.slope  # strong curvature
    else:
        assert step.size <= initial  # backtracking never extrapolates


def test_interpolation_needs_fewer_evaluations_than_halving_from_a_long_step():
    d = ascent()
    for method in ("interpolation", "cubic"):
        halving = LineSearch(method="halving", initial=1.0)(START, d, known, iteration=1)
        interpolated = LineSearch(method=method, initial=1.0)(START, d, known, iteration=1)
        assert interpolated.evaluations < halving.evaluations


def test_wolfe_extrapolates_past_a_short_first_trial_and_bisection_doubles():
    d = ascent()  # the maximiser along d lies near alpha = 0.064
    for method in ("bisection", "wolfe"):
        step = LineSearch(method=method, initial=1e-4)(START, d, known, iteration=1)
        assert step.size > 1e-3 and step.reason == "wolfe"
    doubling = LineSearch(method="bisection", initial=1e-4, max_evaluations=3)
    assert doubling(START, d, known, iteration=1).size == pytest.approx(4e-4)


def test_first_trials_follow_minfunc_with_its_bound_of_one():
    double = LineSearch(initialisation="double")
    assert double.first_trial({"size": 0.01, "start": -5.0}, -4.0, 2.0) == pytest.approx(0.02)
    assert double.first_trial({"size": 0.8, "start": -5.0}, -4.0, 2.0) == 1.0  # min(1, 2 t)
    quadratic = LineSearch(initialisation="quadratic")
    guess = quadratic.first_trial({"size": 0.01, "start": -5.0}, -4.0, 8.0)
    assert guess == pytest.approx(2 * (-4.0 + 5.0) / 8.0)  # 2 (U_k - U_k-1) / phi'(0)
    assert quadratic.first_trial({"size": 0.01, "start": -5.0}, -4.0, 0.5) == 1.0
    assert quadratic.first_trial({"size": 0.01, "start": -3.0}, -4.0, 2.0) == 1.0  # U fell
    assert quadratic.first_trial(None, -4.0, 2.0) == 1.0
    # a previous step from a rule that recorded no start value falls back to doubling
    assert quadratic.first_trial({"size": 0.01, "start": None}, -4.0, 2.0) == pytest.approx(0.02)
    unbounded = LineSearch(initialisation="double", first_trial_max=None, max_step=50.0)
    assert unbounded.first_trial({"size": 8.0, "start": None}, 0.0, 1.0) == 16.0
    assert unbounded.first_trial({"size": 40.0, "start": None}, 0.0, 1.0) == 50.0


def linear(params, seed=None):
    """U(w) = w_0: rises without bound."""
    return Evaluation(params[0].item(), 0, torch.tensor([1.0, 0.0], dtype=f64))


def test_wolfe_at_the_step_cap_returns_it_instead_of_crashing():
    # regression: at the cap, bracketing re-tried the same step and zoomed on lo = hi
    # (ZeroDivisionError in pgn experiment=arm_small optimiser=approximate_newton step.method=wolfe)
    d = direction([1.0, 0.0], [1.0, 0.0])
    for method in ("bisection", "wolfe"):
        step = LineSearch(method=method, max_step=4.0)(START, d, linear, iteration=1)
        assert step.size == 4.0 and step.reason == "max_step"


def far(params, seed=None):
    """U(w) = -(w_0 - 1e8)^2 / 1e16: its maximiser lies 1e8 along e_0."""
    x = params[0] - 1e8
    return Evaluation((-(x**2) / 1e16).item(), 0, torch.stack([-2 * x / 1e16, 0 * x]))


def test_no_hidden_step_cap():
    # regression: a fixed 1e6 cap made every arm search accept its first trial at the cap
    d = direction([1.0, 0.0], far(torch.zeros(2, dtype=f64)).gradient.tolist())
    step = LineSearch(method="wolfe")(torch.zeros(2, dtype=f64), d, far, iteration=1)
    assert step.size > 1e6 and step.reason == "wolfe"  # past the old cap
    previous = {"size": 6e7, "start": None}
    unbounded = LineSearch(method="halving", first_trial_max=None)
    step = unbounded(torch.zeros(2, dtype=f64), d, far, iteration=2, previous=previous)
    assert step.size > 5e7


@pytest.mark.parametrize("method", ALL_METHODS)
def test_searches_never_raise_on_flat_plateaued_or_non_finite_objectives(method):
    def flat(params, seed=None):
        return Evaluation(1.0, 0, torch.zeros(2, dtype=f64))

    def plateau(params, seed=None):  # slope e^-40 at the start, U == 1.0 in float64 beyond
        w = params[0] + 40
        return Evaluation((1 - torch.exp(-w)).item(), 0, torch.stack([torch.exp(-w), 0 * w]))

    def cliff(params, seed=None):  # U = w_0 up to 0.25, not a number beyond
        if params[0] > 0.25:
            return Evaluation(math.nan, 0, torch.full((2,), math.nan, dtype=f64))
        return linear(params)

    zero = torch.zeros(2, dtype=f64)
    rule = LineSearch(method=method)
    step = rule(zero, direction([0.0, 1.0], [0.0, 0.0]), flat, iteration=1)
    assert step.size == 0.0 and step.reason == "not_ascent"
    step = rule(zero, direction([1.0, 0.0], [math.exp(-40), 0.0]), plateau, iteration=1)
    assert step.objective == 1.0  # Armijo's c1 alpha phi'(0) is below round-off: it may accept
    step = rule(zero, direction([1.0, 0.0], [1.0, 0.0]), cliff, iteration=1)
    assert 0 < step.size <= 0.25 and math.isfinite(step.objective)


def test_a_search_that_cannot_move_w_says_so():
    big = torch.tensor([1e20, 0.0], dtype=f64)  # alpha p is below the spacing of floats at w
    d = direction([1e-10, 0.0], [1.0, 0.0])
    step = LineSearch(method="halving")(big, d, linear, iteration=1)
    assert step.size == 0.0 and step.reason == "no_progress" and step.evaluations == 1


@pytest.mark.parametrize("method", ALL_METHODS)
def test_lockstep_equals_one_search_at_a_time(method):
    starts = torch.tensor([[3.0, 1.0], [0.0, 0.0], [1.5, -3.0]], dtype=f64)
    directions = [ascent(w) for w in starts]
    previous = [None, {"size": 0.3, "start": -40.0}, {"size": 0.01, "start": -9.0}]
    rule = LineSearch(method=method, initialisation="quadratic")
    calls = []

    def batched(rows, points):
        calls.append(points.shape[0])
        for point, i in zip(points, rows, strict=True):  # each point lies on its own row's line
            offset, vector = point - starts[i], directions[i].vector
            assert abs(offset[0] * vector[1] - offset[1] * vector[0]) < 1e-12
        return [known(p) for p in points]

    together = rule.lockstep(starts, directions, batched, previous=previous)
    alone = [
        rule(w, d, known, iteration=2, previous=p)
        for w, d, p in zip(starts, directions, previous, strict=True)
    ]
    assert together == alone
    assert len(calls) == max(s.evaluations for s in alone)  # one batched call per round


def test_line_search_refuses_a_descent_direction():
    rule = LineSearch()
    step = rule(torch.zeros(1, dtype=f64), direction([1.0], [-1.0]), None, iteration=1)
    assert step.size == 0.0 and step.reason == "not_ascent"


def test_wolfe_without_gradients_is_named():
    def no_gradient(params, seed=None):
        return Evaluation(known(params).score)

    for method in ("cubic", "bisection", "wolfe"):
        with pytest.raises(ValueError, match="needs evaluate\\(\\) to give gradients"):
            LineSearch(method=method)(START, ascent(), no_gradient, iteration=1)


def test_bad_step_arguments_are_named():
    with pytest.raises(ValueError, match="alpha must be > 0, got 0"):
        Fixed(0)
    with pytest.raises(ValueError, match=r"need 0 < c1 < c2 < 1, got c1=2"):
        LineSearch(c1=2)
    with pytest.raises(ValueError, match="method must be one of"):
        LineSearch(method="golden")
    with pytest.raises(ValueError, match="max_step must be finite and > 0, got inf"):
        LineSearch(max_step=math.inf)
    with pytest.raises(ValueError, match="candidates must be positive"):
        StepSet((1.0, -1.0))


def trials(rule, evaluate, d, start=START):
    seen = []

    def recording(params, seed=None):
        seen.append(((params - start) @ d.vector / (d.vector @ d.vector)).item())
        return evaluate(params, seed)

    rule(start, d, recording, iteration=1)
    return seen[1:]  # after phi(0)


def test_each_backtracking_rule_takes_its_own_second_trial():
    # phi(alpha) = alpha - alpha^3 along e_0: a cubic, maximal at 1/sqrt(3); at alpha = 1,
    # phi = 0 fails Armijo. The cubic from values and slopes is phi itself: it lands there.
    def cubic(params, seed=None):
        a = params[0]
        return Evaluation((a - a**3).item(), 0, torch.stack([1 - 3 * a**2, 0 * a]))

    zero, d = torch.zeros(2, dtype=f64), direction([1.0, 0.0], [1.0, 0.0])
    second = {m: trials(LineSearch(method=m), cubic, d, zero)[1] for m in ("halving", "cubic")}
    second["interpolation"] = trials(LineSearch(method="interpolation"), cubic, d, zero)[1]
    assert second["halving"] == 0.5
    assert second["cubic"] == pytest.approx(1 / 3**0.5, rel=1e-12)
    assert second["interpolation"] == pytest.approx(
        0.5
    )  # the quadratic through phi(0), phi'(0), phi(1)

    # ... and with a quadratic phi, value interpolation lands on its maximiser at once
    def quadratic(params, seed=None):
        a = params[0]
        return Evaluation((a - a**2).item(), 0, torch.stack([1 - 2 * a, 0 * a]))

    d = direction([2.0, 0.0], [1.0, 0.0])  # phi(alpha) = 2 alpha - 4 alpha^2: maximal at 1/4
    assert trials(LineSearch(method="interpolation"), quadratic, d, zero)[1] == pytest.approx(0.25)


def test_wolfe_extrapolates_tenfold_where_bisection_doubles():
    d = direction([1.0, 0.0], [1.0, 0.0])
    capped = dict(max_evaluations=4, first_trial_max=None)
    assert trials(LineSearch(method="bisection", **capped), linear, d) == [1.0, 2.0, 4.0, 8.0]
    assert trials(LineSearch(method="wolfe", **capped), linear, d) == [1.0, 10.0, 100.0, 1000.0]


@pytest.mark.parametrize("method", ["bisection", "wolfe"])
def test_a_zoom_on_a_plateau_keeps_the_brackets_lower_end_as_minfunc_does(method):
    # U is 1.0 in float64 everywhere along d, its slope 1e-30: alpha = 1 passes Armijo, fails the
    # curvature condition, and the next trial's equal value brackets [1, 2] (or [1, 10]); the zoom
    # cannot finish, and returns alpha = 1 (minFunc: the bracket's end with the lower f; ties to
    # the first) rather than stopping the run
    def plateau(params, seed=None):
        return Evaluation(1.0, 0, torch.tensor([1e-30, 0.0], dtype=f64))

    d = direction([1.0, 0.0], [1e-30, 0.0])
    step = LineSearch(method=method)(torch.zeros(2, dtype=f64), d, plateau, iteration=1)
    assert (step.size, step.reason, step.objective) == (1.0, "bracket", 1.0)
