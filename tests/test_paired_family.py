"""pgn.experiments.paired_family: a pre-registered family of paired t tests, against values
computed by hand (scipy.stats.ttest_1samp gave the same p and interval)."""

from pathlib import Path

import pytest

from pgn.experiments import paired_family

ROOT = Path(__file__).resolve().parents[1]
SEEDS = [3, 4, 5, 6, 7]
# d = reference - other on the five seeds: mean 2, s.d. sqrt(2.5), t = 2.828, p 0.0474;
# mean -3, t = -4.243, p 0.0132; mean 0, p 1
DIFFERENCES = {"B": [1, 2, 3, 4, 0], "C": [-1, -2, -3, -4, -5], "D": [-1, 1, 0, 2, -2]}
PLAN = {"environment": "E-v0", "seeds": SEEDS, "reference": "ref", "pairs": list(DIFFERENCES),
        "alpha": 0.05, "file": "plan.yaml"}  # fmt: skip


def _rows(differences=DIFFERENCES):
    rows = [{"env": "E-v0", "method": "ref", "seed": s, "return": 10.0} for s in SEEDS]
    rows += [{"env": "Other-v0", "method": "B", "seed": s, "return": 1e6} for s in SEEDS]
    for method, d in differences.items():
        rows += [{"env": "E-v0", "method": method, "seed": s, "return": 10.0 - x}
                 for s, x in zip(SEEDS, d, strict=True)]  # fmt: skip
    return rows


def test_each_pair_is_reference_minus_other_in_the_plans_seed_order():
    found = paired_family.differences(_rows(), PLAN)
    assert {m: d.tolist() for m, d in found.items()} == DIFFERENCES


def test_the_verdicts_follow_holm_over_the_family_and_the_sign_of_the_mean():
    """C (p 0.0132, x 3 = 0.0397) is below alpha with a negative mean: the reference returns
    less. B (p 0.0474) would be supported alone, but Holm makes it 2 x 0.0474 = 0.0948."""
    text = paired_family.report(_rows(), PLAN)
    assert "| ref - B | 5 | +2.0 [+0.0, +4.0] | 1.6 | 0.0474 | 0.0948 | inconclusive |" in text
    assert "| ref - C | 5 | -3.0 [-5.0, -1.0] | 1.6 | 0.0132 | 0.0397 | not supported |" in text
    assert "| ref - D | 5 | +0.0 [-2.0, +2.0] | 1.6 | 1 | 1 | inconclusive |" in text
    assert "Holm over the 3" in text and "seeds 3-7 (n = 5)" in text
    scattered = {**PLAN, "seeds": [3, 5, 7]}
    rows = [r for r in _rows() if r["seed"] in (3, 5, 7)]
    assert "seeds 3, 5, 7 (n = 3)" in paired_family.report(rows, scattered)


def test_a_run_the_plan_needs_and_the_rows_lack_is_named():
    rows = [r for r in _rows() if (r["method"], r["seed"]) != ("D", 6)]
    with pytest.raises(SystemExit, match=r"\('D', 6\)"):
        paired_family.report(rows, PLAN)


def test_a_plan_is_told_apart_from_make_compares_and_checked_for_its_keys(tmp_path):
    preregistration = ROOT / "docs" / "preregistration"
    assert paired_family.is_plan(preregistration / "hopper_full.yaml")
    assert not paired_family.is_plan(preregistration / "gymnasium.yaml")
    plan = paired_family.load_plan(preregistration / "hopper_full.yaml")
    assert plan["pairs"] == ["TRPO", "natural, actor-critic"] and plan["seeds"] == [0, 1, 2, 3, 4]
    partial = tmp_path / "partial.yaml"
    partial.write_text("environment: Hopper-v5\npairs: [TRPO]\n")
    with pytest.raises(SystemExit, match="lacks seeds, reference, alpha"):
        paired_family.load_plan(partial)


def test_a_plan_the_report_cannot_use_stops_compare_before_any_run(tmp_path):
    from pgn.experiments import compare

    partial = tmp_path / "partial.yaml"
    partial.write_text("environment: Hopper-v5\npairs: [TRPO]\n")
    out = tmp_path / "out"
    with pytest.raises(SystemExit, match="lacks seeds, reference, alpha"):
        compare.main(["--envs", "CartPole-v1", "--seeds", "1", "--methods", "steepest, "
                      "actor-critic", "--out", str(out), "--plan", str(partial)])  # fmt: skip
    assert not out.exists()
