"""The MuJoCo comparison's report (pgn.experiments.zoo_comparison) on made-up records: the plan
enforced (runs not run, records of another commit), TOST and the margin by hand, the IQM."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from pgn.experiments import zoo_comparison

ROOT = Path(__file__).resolve().parent.parent
PLAN = yaml.safe_load((ROOT / "docs/preregistration/mujoco_1m.yaml").read_text())
PUBLISHED = yaml.safe_load((ROOT / "docs/results/data/published_mujoco.yaml").read_text())
COMMIT = "a" * 40
LEVELS = {"trpo": 1000.0, "ppo": 900.0, "natural": 1010.0, "approximate_newton": 1100.0}


def rows(skip=(), other=()):
    made = []
    for env, seeds in PLAN["environments"].items():
        for role, name in PLAN["methods"].items():
            for i, seed in enumerate(seeds):
                if (env, role, seed) in skip:
                    continue
                commit = "b" * 40 if (env, role, seed) in other else COMMIT
                made.append({"env": env, "method": name, "seed": seed, "steps": 1_000_000,
                             "seconds": 600.0, "return": LEVELS[role] + 10 * (i % 3 - 1),
                             "commits": [commit], "dirty": False})  # fmt: skip
    return made


def test_every_planned_run_is_tested_and_the_verdicts_follow_the_plan():
    text = zoo_comparison.report(PLAN, rows(), COMMIT, PUBLISHED)
    assert "Every planned run is the plan's." in text
    # natural - TRPO is 10 on every seed: the interval [10, 10] is inside +-100
    assert text.count("| equivalent |") == 3 and text.count("| met |") == 3
    assert "| approximate_newton, zoo TRPO preset | 1.099 [" in text  # 1099 / TRPO's 999
    assert "| TRPO | Hopper | zoo_benchmark | 3618.386 ± 356.768 |" in text


def test_a_missing_run_and_a_foreign_record_are_named_and_leave_their_environment_out():
    skip = {("Walker2d-v5", "ppo", 303)}
    other = {("HalfCheetah-v5", "natural", 300)}
    text = zoo_comparison.report(PLAN, rows(skip, other), COMMIT, PUBLISHED)
    assert "Walker2d-v5 PPO (zoo) seed 303: not run" in text
    assert f"HalfCheetah-v5 natural, zoo TRPO preset seed 300: made by ['{'b' * 40}']" in text
    assert text.count("| equivalent |") == 1  # Hopper alone is complete
    assert "IQM of scores" not in text  # the IQM needs every environment


def test_the_stratified_iqm_resamples_within_each_environment():
    by_env = [np.array([1.0, 2.0, 3.0, 4.0]), np.array([10.0, 10.0, 20.0, 30.0])]
    iqm, low, high = zoo_comparison.stratified_iqm(by_env, 500, 0)
    assert iqm == pytest.approx(6.75)  # the middle half of the 8 pooled: 3, 4, 10, 10
    assert low <= iqm <= high and high <= 20.0
