"""pgn.experiments.aggregate (issue 23, item 6-7): normalisation, the targets, the overall rule,
rliable's probability of improvement and IQM on known scores, the wall-time ratio, and the
plan's random-policy bounds against the function that measured them."""

from pathlib import Path

import numpy as np
import pytest

from pgn.experiments import aggregate

PLAN = Path(__file__).resolve().parents[1] / "docs/preregistration/gymnasium.yaml"


def plan(**changes):
    base = aggregate.load_plan(PLAN)
    base.update({"seeds": list(range(8)), "bootstrap": {"reps": 200, "seed": 0,
                 "method": "percentile"}})  # fmt: skip
    base.update(changes)
    return base


def rows_at(fraction, method, p, seconds=50.0):
    """Rows of `method` whose normalised score on every environment and seed is fraction(seed)."""
    out = []
    for env_id in p["environments"]:
        low, best = p["normalisation"][env_id]
        for seed in p["seeds"]:
            value = low + (best - low) * fraction(seed)
            out.append({"env": env_id, "method": method, "seed": seed, "steps": 100_000,
                        "seconds": seconds, "return": value})  # fmt: skip
    return out


def test_the_plan_has_every_key_the_report_reads_and_a_missing_one_is_named(tmp_path):
    aggregate.load_plan(PLAN)
    broken = tmp_path / "plan.yaml"
    broken.write_text(PLAN.read_text().replace("targets:", "goals:"))
    with pytest.raises(SystemExit, match="lacks targets"):
        aggregate.load_plan(broken)


def test_scores_are_0_at_the_random_policy_and_1_at_the_best_return():
    p = plan(methods=["a"])
    rows = [*rows_at(lambda s: 0.0, "a", p)]
    rows[1]["return"] = p["normalisation"][rows[1]["env"]][1]  # seed 1, first environment
    x = aggregate.scores(rows, p)["a"]
    assert x.shape == (8, 4)
    assert x[1, 0] == pytest.approx(1.0) and np.abs(np.delete(x.ravel(), 4)).max() < 1e-12


def test_a_run_missing_from_the_plan_is_named():
    p = plan(methods=["a"])
    rows = rows_at(lambda s: 0.5, "a", p)[1:]
    with pytest.raises(ValueError, match="1 runs of the plan lack a row: \\('a', 'CartPole-v1', 0"):
        aggregate.scores(rows, p)


def test_the_target_is_met_only_when_the_t_intervals_lower_end_is_above_it():
    """Differences reference - TRPO of -10 +- 1 on CartPole (target -25: met) and of -20 +- 1
    on Acrobot (target -15: missed by the lower end's distance to it)."""
    p = plan(methods=["ref", "TRPO"], reference="ref")
    rows = rows_at(lambda s: 0.5, "TRPO", p)
    ref = rows_at(lambda s: 0.5, "ref", p)
    for r in ref:
        r["return"] += {"CartPole-v1": -10.0, "Acrobot-v1": -20.0}.get(r["env"], 0.0)
        r["return"] += 1.0 if r["seed"] % 2 else -1.0
    lines = aggregate.targets_table([*rows, *ref], p)
    cartpole = next(line for line in lines if line.startswith("| CartPole-v1"))
    acrobot = next(line for line in lines if line.startswith("| Acrobot-v1"))
    assert cartpole.endswith("| met |")
    low = -20.0 - 2.365 * 1.069 / np.sqrt(8)  # t(7) 0.975 quantile, sd of +-1 over 8
    assert f"missed by {-15 - low:.1f}" in acrobot


def test_the_overall_rule_reads_the_interval_against_one_half():
    assert aggregate.verdict_interval(0.51, 0.9) == "supported"
    assert aggregate.verdict_interval(0.1, 0.49) == "not supported"
    assert aggregate.verdict_interval(0.5, 0.9) == "inconclusive"
    assert aggregate.verdict_interval(0.2, 0.5) == "inconclusive"


def test_probability_of_improvement_is_one_half_between_equals_and_one_for_a_dominant_method():
    p = plan(methods=["ref", "same", "worse"], reference="ref")
    rows = [*rows_at(lambda s: s / 10, "ref", p), *rows_at(lambda s: s / 10, "same", p),
            *rows_at(lambda s: s / 10 - 1, "worse", p)]  # fmt: skip
    poi = aggregate.improvements(p, aggregate.scores(rows, p))
    assert poi["same"][0] == pytest.approx(0.5)
    assert poi["worse"] == pytest.approx((1.0, 1.0, 1.0))
    assert poi["same"][1] < 0.5 < poi["same"][2]


def test_iqm_drops_the_outer_quarters():
    """Scores 0..7 on every environment, one run a seed: the IQM is the mean of the middle half
    (2..5 -> 3.5), the mean 3.5 too; a far outlier moves the mean and not the IQM."""
    p = plan(methods=["a", "b"], reference="a")
    rows = [*rows_at(lambda s: float(s), "a", p), *rows_at(lambda s: float(s), "b", p)]
    for r in rows:
        if r["method"] == "b" and r["seed"] == 7:
            r["return"] *= 100  # normalised 700-ish on every environment
    lines = aggregate.aggregates_table(p, aggregate.scores(rows, p), {"b": (0.5, 0.4, 0.6)})
    a = next(line for line in lines if line.startswith("| a |"))
    b = next(line for line in lines if line.startswith("| b |"))
    iqm, mean = (lambda line: line.split("|")[2].strip()), (lambda line: line.split("|")[3].strip())
    assert iqm(a).startswith("3.500") and iqm(b).startswith("3.500")
    assert mean(a).startswith("3.500") and not mean(b).startswith("3.500")


def test_the_wall_time_ratio_is_the_references_seconds_over_the_peers():
    p = plan(methods=["ref", "TRPO"], reference="ref")
    rows = [*rows_at(lambda s: 0.5, "ref", p, seconds=40.0),
            *rows_at(lambda s: 0.5, "TRPO", p, seconds=80.0)]  # fmt: skip
    lines = aggregate.wall_table(rows, p)
    assert all(line.endswith("| 40 | 80 | 0.50 | met |") for line in lines[2:])
    rows = [*rows_at(lambda s: 0.5, "ref", p, seconds=90.0),
            *rows_at(lambda s: 0.5, "TRPO", p, seconds=80.0)]  # fmt: skip
    assert aggregate.wall_table(rows, p)[2].endswith("| 1.12 | missed |")


@pytest.mark.parametrize("env_id", ["CartPole-v1", "Acrobot-v1", "Pendulum-v1"])
def test_the_plans_random_bounds_are_what_random_score_measures(env_id):
    """InvertedPendulum-v5 needs MuJoCo, which only make compare's environment has."""
    assert aggregate.random_score(env_id) == pytest.approx(
        aggregate.load_plan(PLAN)["normalisation"][env_id][0], abs=0.05
    )
