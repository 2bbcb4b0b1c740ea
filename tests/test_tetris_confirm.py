"""The pre-registered Tetris confirmation: its plan is read as committed, and its report gives the
primary verdict only once every planned repetition has finished."""

import numpy as np
import pytest

from pgn.experiments.tetris_confirm import PLAN, load_plan, load_scores, report, save_scores


def _values(n: int, gain: float) -> dict:
    """Scores log(1 + L) of 31 iterations for n repetitions; AN ahead of natural by `gain`
    (plus noise) at every iteration."""
    rng = np.random.default_rng(0)
    base = rng.normal(6.0, 0.3, (n, 31))
    noise = rng.normal(0.0, 0.05, (n, 31))
    return {
        "natural": dict(enumerate(base)),
        "approximate_newton": dict(enumerate(base + gain + noise)),
    }


def test_the_committed_plan_names_one_primary_test_on_fresh_seeds():
    plan = load_plan(PLAN)
    assert plan["master"] not in (0, 1)  # tetris_claim's and its variant's seeds
    assert plan["primary"]["reference"] == "approximate_newton"
    assert plan["primary"]["other"] in plan["optimisers"]
    assert plan["repetitions"] == 23 and plan["primary"]["mark"] == 30


@pytest.mark.parametrize("gain, verdict", [(0.2, "supported"), (-0.2, "not supported")])
def test_the_primary_verdict_is_approximate_newton_minus_the_other(gain, verdict):
    plan = load_plan(PLAN)
    text = report(_values(plan["repetitions"], gain), plan)
    primary = next(line for line in text.splitlines() if "**primary**" in line)
    assert f"**{verdict}**" in primary
    assert f"| {plan['repetitions']} |" in primary
    ratio = float(primary.split("|")[4].split()[0])
    assert ratio == pytest.approx(np.exp(gain), rel=0.05)


def test_no_verdict_before_every_planned_repetition_has_finished():
    plan = load_plan(PLAN)
    text = report(_values(plan["repetitions"] - 1, 0.2), plan)
    assert "none yet (22 of 23)" in text and "**supported**" not in text
    assert "No result: 0 of 23" in report({}, plan)


def test_the_published_scores_rebuild_the_report_exactly(tmp_path):
    plan = load_plan(PLAN)
    values = _values(plan["repetitions"], 0.1)
    save_scores(values, tmp_path / "scores.csv")
    again = load_scores(tmp_path / "scores.csv")
    assert report(again, plan) == report(values, plan)
    assert all(np.array_equal(again[n][r], values[n][r]) for n in values for r in values[n])
