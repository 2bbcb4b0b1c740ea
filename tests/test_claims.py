"""The claims report: its paired comparisons on known cases, the tuning split of the nonlinear
report, and the exact checks' verdicts."""

import math
from pathlib import Path

import numpy as np
import pytest

from pgn.experiments import claim_checks, claim_rows
from pgn.experiments import nonlinear as report_nonlinear
from pgn.experiments.paired import NOT_TESTABLE


def _records(values: dict, key: str = "objective", **fields) -> list[dict]:
    return [
        {"optimiser": name, "repetition": i, key: v, **fields}
        for name, by_instance in values.items()
        for i, v in by_instance.items()
    ]


SPEC = {"measure": "difference", "tie": 0.0}


def test_a_comparison_family_gets_sign_tests_holm_and_verdicts():
    values = {
        "approximate_newton": {i: 2.0 for i in range(8)},
        "steepest": {i: 1.0 for i in range(8)},  # loses every pair: supported
        "natural": {i: 3.0 for i in range(8)},  # wins every pair: not supported
        "em": {i: 2.0 + (-1) ** i for i in range(8)},  # half and half: inconclusive
        "newton": {i: 1.0 if i < 5 else 3.0 for i in range(8)},  # 5 wins, 3 losses: inconclusive
    }
    pairs = [("approximate_newton", o) for o in ("steepest", "natural", "em", "newton")]
    rows = claim_rows.family_rows("toy", {**SPEC, "pairs": pairs}, _records(values), "", "toy")
    verdicts = ["supported", "not supported", "inconclusive", "inconclusive"]
    assert [r.verdict for r in rows] == verdicts
    assert rows[0].estimate == "1" and rows[0].interval == "[1, 1]" and rows[0].n == "8"
    assert "Holm 0.0312" in rows[0].statistic  # 4 * 2 / 2**8
    assert rows[0].experiment == "toy (family toy)"


def test_five_untied_pairs_are_not_testable_and_six_are():
    """2 / 2^5 = 0.0625 > 0.05: five wins of five cannot be significant; six of six can."""
    for n, verdict, interval in ((5, NOT_TESTABLE, "n < 6"), (6, "supported", "[1, 1]")):
        values = {"a": {i: 2.0 for i in range(n)}, "b": {i: 1.0 for i in range(n)}}
        (row,) = claim_rows.family_rows("f", {**SPEC, "pairs": [("a", "b")]}, _records(values),
                                        "", "t")  # fmt: skip
        assert (row.verdict, row.interval) == (verdict, interval)
    tied = {"a": {i: 1.0 for i in range(9)}, "b": {i: 1.0 for i in range(9)}}
    tied["a"].update({0: 2.0, 1: 2.0})  # 9 pairs, 2 untied: still not testable
    (row,) = claim_rows.family_rows("f", {**SPEC, "pairs": [("a", "b")]}, _records(tied), "", "t")
    assert row.verdict == NOT_TESTABLE and row.n == "9"


def _arm(reached: dict, budget: int = 100) -> list[dict]:
    """arm records: reached {optimiser: {instance: iteration or None}}, protocol fixed."""
    return [
        {"optimiser": name, "noise": "fixed", "repetition": i, "budget": budget,
         "reach_iteration": None if t is None else float(t),
         "reach_seconds": None if t is None else t / 10, "seconds": budget / 10}
        for name, by_instance in reached.items() for i, t in by_instance.items()
    ]  # fmt: skip


ARM = {"measure": "time_to_target", "tie": 0.0, "noise": "fixed", "pairs": [("a", "b")]}


def test_never_reaching_is_a_loss_two_nevers_tie_and_nothing_prints_inf():
    """a reaches on 6 (b on none): 6 wins; both never on 2: ties. The estimate is the paired win
    probability 6/6 with its Clopper-Pearson interval [0.541, 1] (0.025^(1/6) = 0.541)."""
    records = _arm({"a": dict(enumerate([3] * 6 + [None] * 2)), "b": dict.fromkeys(range(8))})
    (row,) = claim_rows.family_rows("arm", ARM, records, "", "arm")
    assert "6/0/2" in row.statistic and row.verdict == "supported"
    assert (row.estimate, row.interval) == ("1", "[0.541, 1]")
    (details,) = claim_rows.arm_details(ARM, records)
    assert details[1] == "6/8 [0.349, 0.968]" and details[2] == "0/8 [0, 0.369]"
    assert details[3] == "6/0, p 0.0312"  # McNemar: 2 / 2^6
    assert details[4] == "3 [3, > 100]" and details[5] == "> 100 [> 100, > 100]"
    assert details[6] == "both reached < 2"
    assert "inf" not in " ".join([*details, row.estimate, row.interval])


def test_time_to_target_tells_the_pair_apart_and_its_ratio_is_on_both_reached():
    """a takes 4 iterations where b takes 9 on 7 instances, b alone reaches on the 8th: 7 wins of
    8, and the (1 + iterations) ratio 5 / 10 on the 7 both reached. Swapped, the pair loses."""
    a = {**{i: 4 for i in range(7)}, 7: None}
    b = {i: 9 for i in range(8)}
    (row,) = claim_rows.family_rows("arm", ARM, _arm({"a": a, "b": b}), "", "arm")
    assert "7/1/0" in row.statistic and row.estimate == "0.875"
    (details,) = claim_rows.arm_details(ARM, _arm({"a": a, "b": b}))
    assert details[6] == "0.5 [0.5, 0.5] (7)" and details[3] == "0/1, p 1"
    swapped = {**ARM, "pairs": [("b", "a")]}
    (row,) = claim_rows.family_rows("arm", swapped, _arm({"a": a, "b": b}), "", "arm")
    assert "1/7/0" in row.statistic and row.estimate == "0.125"


def test_log_ratio_ties_within_the_stated_tolerance():
    """Two runs at one optimum differ by rounding (1e-13 in log U): tied at tie = 1e-9."""
    values = {"a": {i: 1.0 + 1e-13 for i in range(8)}, "b": {i: 1.0 for i in range(8)}}
    spec = {"measure": "log_ratio", "tie": 1e-9, "pairs": [("a", "b")]}
    (row,) = claim_rows.family_rows("tab", spec, _records(values), "", "tab")
    assert "0/0/8" in row.statistic and row.verdict == NOT_TESTABLE
    (row,) = claim_rows.family_rows("tab", {**spec, "tie": 0.0}, _records(values), "", "tab")
    assert "8/0/0" in row.statistic and row.verdict == "supported"


def test_a_family_reads_only_its_estimator_or_protocol():
    values = {"a": {i: 2.0 for i in range(8)}, "b": {i: 1.0 for i in range(8)}}
    records = _records(values, estimator="exact") + _records(
        {"a": {i: 1.0 for i in range(8)}, "b": {i: 2.0 for i in range(8)}}, estimator="forward"
    )
    spec = {**SPEC, "pairs": [("a", "b")]}
    for estimator, verdict in (("exact", "supported"), ("forward", "not supported")):
        (row,) = claim_rows.family_rows("t", {**spec, "estimator": estimator}, records, "", "t")
        assert row.verdict == verdict and row.n == "8"


def test_an_infinite_estimate_is_an_error_not_a_cell():
    with pytest.raises(ValueError, match="non-finite"):
        claim_rows.fmt(math.inf)
    assert claim_rows.fmt(None) == "not reached"


def _run(optimiser, alpha, repetition, final):
    """A nonlinear record (pgn.experiments.nonlinear.COLUMNS); rows 4 and 5 tune."""
    return {
        "optimiser": optimiser,
        "step": "linear_anneal",
        "alpha": alpha,
        "repetition": repetition,
        "tuning": repetition >= 4,
        "added": False,
        "objective": final,
    }


def test_nonlinear_scales_are_chosen_on_the_tuning_rows_only():
    """alpha 1 wins on the tuning rows (4, 5), alpha 2 on the evaluated ones: 1 is chosen, and
    only the evaluated rows at alpha 1 are reported."""
    runs = [_run("approximate_newton", 1.0, r, 10.0 if r >= 4 else 1.0) for r in range(6)]
    runs += [_run("approximate_newton", 2.0, r, 5.0 if r >= 4 else 20.0) for r in range(6)]
    assert report_nonlinear.best_scales(runs) == {"approximate_newton": 1.0}
    picked = report_nonlinear.chosen(runs)["approximate_newton"]
    assert sorted(r["repetition"] for r in picked) == [0, 1, 2, 3]
    assert all(r["alpha"] == 1.0 for r in picked)


def test_the_exact_checks_hold_where_the_theory_says():
    rows = {r.claim: r for r in claim_checks.h2_semidefinite() + claim_checks.affine_invariance()}
    rows.update(
        {r.claim: r for r in claim_checks.em_equals_newton_step() + claim_checks.decomposition()}
    )
    for claim, row in rows.items():
        if not claim.startswith("("):
            assert row.verdict == "holds", (claim, row.estimate)
    assert float(rows["the approximate Newton direction is affine invariant"].estimate) < 1e-10
    contrast = rows["(contrast) for a Gibbs policy, log pi not quadratic, they differ"]
    assert float(contrast.estimate) > 1e-2  # EM is not the Newton step there: the check has power
    assert np.isfinite(
        float(rows["H2 is negative semidefinite (Gibbs policy, rewards >= 0)"].estimate)
    )


def test_the_nonlinear_grids_come_from_the_preset_and_tune_on_its_tuning_rows(tmp_path):
    from pgn.experiments import reproduce

    small = reproduce.SCALES["small"]
    tuning = reproduce.nonlinear_tuning_sweeps(small, tmp_path)
    grids = {o[1]: (o[2], o[3], o[4]) for o in tuning}
    assert grids["optimiser=approximate_newton"] == (
        "step=linear_anneal",
        "step.alpha=1,6,12,18,24",
        "seeds.repetition=range(50,60)",
    )
    assert grids["optimiser=steepest"][1] == "step.alpha=0.0001,0.001,0.01,0.1,1,2,4"
    best = {"approximate_newton": 24.0, "gauss_newton": 1.0, "steepest": 0.1, "natural": 2.0}
    evaluated = reproduce.nonlinear_sweeps(small, tmp_path, best)
    assert evaluated[0][3:5] == ["step.alpha=24", "seeds.repetition=range(0,50)"]
    assert evaluated[-1][1:3] == ["optimiser=em", "step=fixed"]


def test_a_grid_grows_past_the_edge_its_best_lies_on_every_optimiser_alike():
    from pgn.experiments.sweeps import extended

    grid = [1.0, 6.0, 24.0]
    assert extended(grid, 24.0, grid) == [48.0] and extended(grid, 1.0, grid) == [0.5]
    assert extended(grid, 6.0, grid) == []
    assert extended([1.0, 6.0, 192.0], 192.0, grid) == []  # grown EXTENSIONS (3) times: stop
    assert extended([0.125, 6.0, 24.0], 0.125, grid) == []


def test_tuning_runs_the_grown_scales_until_the_best_lies_inside(tmp_path, monkeypatch):
    """Final U peaks at alpha = 60 for approximate Newton (grid 1..24: grows to 48 then 96, best
    48) and at the grid's lowest scale for steepest ascent (grows down three times, then stops)."""
    from pgn.experiments import reproduce

    swept = []

    def runs(_):
        return [
            _run(name, alpha, 5, -abs(math.log(alpha / 60)) if name == "approximate_newton"
                 else -alpha)
            for name, alpha in swept
        ]  # fmt: skip

    def run_sweep(overrides):
        name = overrides[1].split("=")[1]
        swept.extend((name, float(a)) for a in overrides[3].split("=")[1].split(","))

    monkeypatch.setattr(reproduce, "run_sweep", run_sweep)
    monkeypatch.setattr(reproduce.report_nonlinear, "finished", runs)
    best = reproduce.tune_nonlinear(reproduce.SCALES["small"], tmp_path)
    assert best["approximate_newton"] == 48.0 and best["steepest"] == 0.0001 / 8
    grown = [a for name, a in swept if name == "approximate_newton"]
    assert grown == [1, 6, 12, 18, 24, 48, 96]
    assert len(swept) == len(set(swept))  # no scale is run twice


def test_every_small_sweep_runs_on_the_preregistered_master(tmp_path):
    import yaml

    from pgn.experiments import sweeps

    plan = yaml.safe_load(Path("docs/preregistration/claims.yaml").read_text())
    small = sweeps.SCALES[plan["scale"]]
    choice = {"method": "wolfe", "initialisation": "unit"}
    best = {"approximate_newton": 24.0, "gauss_newton": 1.0, "steepest": 0.1, "natural": 2.0}
    jobs = [
        *sweeps.tabular_sweeps(small, tmp_path),
        *sweeps.tetris_sweeps(small, tmp_path),
        sweeps.arm_tuning_sweep(small, tmp_path),
        *sweeps.arm_sweeps(small, tmp_path, {"steepest": choice}),
        *sweeps.nonlinear_tuning_sweeps(small, tmp_path),
        *sweeps.nonlinear_sweeps(small, tmp_path, best),
    ]
    assert all(f"seeds.master={plan['master']}" in job for job in jobs)
    assert plan["master"] != 0  # fresh: every earlier make reproduce ran on master 0


def test_the_natural_step_rule_cannot_be_met_by_an_imprecise_interval():
    """An interval that holds 1 but reaches past [0.5, 2] is inconclusive, not support."""
    from pgn.experiments.paired import MedianInterval

    verdict = claim_checks.step_verdict
    accept = (0.5, 2.0)
    assert verdict(20, 20, MedianInterval(1.0, 0.3, 8.0, 0.96), accept) == "inconclusive"
    assert verdict(20, 20, MedianInterval(1.0, 0.8, 1.3, 0.96), accept) == "supported"
    assert verdict(19, 20, MedianInterval(1.0, 0.8, 1.3, 0.96), accept) == "not supported"
    assert verdict(20, 20, MedianInterval(8.0, 6.0, 8.0, 0.96), accept) == "not supported"


def test_a_run_that_stopped_early_is_censored_past_every_run_not_at_its_stop():
    """6 of 8 runs stop at 0.04 s without reaching the target, 2 reach it at 5 s: the median time
    is not reached (censored at their stops, S would fall to 0 at 5 s with 2 runs at risk)."""
    records = _arm({"a": {i: (50 if i < 2 else None) for i in range(8)},
                    "b": {i: 40 for i in range(8)}})  # fmt: skip
    for r in records:
        if r["optimiser"] == "a" and r["reach_seconds"] is None:
            r["seconds"] = 0.04
    (details,) = claim_rows.arm_details(ARM, records)
    assert details[7].split("; ")[0].startswith("> 10 [")


def test_records_off_the_plan_are_reported_as_exploratory_per_tabular_size(tmp_path, monkeypatch):
    """The paper scale's records (tabular_S<S>.csv, another scale than the plan's) give the same
    families, one per size, under an 'exploratory' heading."""
    import shutil

    from pgn.experiments import claims

    for name in ("h2_semidefinite", "affine_invariance", "em_equals_newton_step", "decomposition",
                 "natural_step_gibbs"):  # fmt: skip
        monkeypatch.setattr(claims.checks, name, lambda: [])
    monkeypatch.setattr(claims.checks, "natural_step_arm", lambda plan: ([], {}))
    data = tmp_path / "paper"
    data.mkdir()
    small = Path("docs/results/data/small")
    shutil.copy(small / "tabular.csv", data / "tabular_S10.csv")
    text = claims.report(data, tmp_path / "claims.md")
    assert "exploratory: these records are on seeds.master [3] at the paper scale" in text
    assert "| tabular_S10, S = 10 (family tabular_exact) |" in text
    assert "| comparisons (exploratory) | 2 |" in text  # AN beats EM, both statistics
