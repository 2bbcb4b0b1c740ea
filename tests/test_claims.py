"""The claims report: its paired comparisons on known cases, the tuning split of the nonlinear
report, and the exact checks' verdicts."""

import math
from pathlib import Path

import numpy as np

from pgn.experiments import claims
from pgn.experiments import nonlinear as report_nonlinear


def test_a_comparison_family_gets_sign_tests_holm_and_verdicts():
    wins = {i: 2.0 for i in range(8)}
    values = {
        "approximate_newton": wins,
        "steepest": {i: 1.0 for i in range(8)},  # loses every pair: supported
        "natural": {i: 3.0 for i in range(8)},  # wins every pair: not supported
        "em": {i: 2.0 + (-1) ** i for i in range(8)},  # half and half: inconclusive
    }
    pairs = [("approximate_newton", o) for o in ("steepest", "natural", "em")]
    rows = claims.compare("toy", values, "difference", True, "", pairs)
    assert [r.verdict for r in rows] == ["supported", "not supported", "inconclusive"]
    assert rows[0].estimate == "1" and rows[0].interval == "[1, 1]" and rows[0].n == "8"
    assert "Holm 0.0234" in rows[0].statistic  # 3 * 2 / 2**8
    lower = claims.compare("toy", {"a": {0: 1.0}, "b": {0: 2.0}}, "t", False, "", [("a", "b")])
    assert lower[0].interval == "n < 6"


def test_never_reaching_counts_as_a_loss_and_two_nevers_as_a_tie():
    inf = math.inf
    values = {"a": dict(enumerate([1.0] * 6 + [inf, inf])), "b": dict(enumerate([inf] * 8))}
    (row,) = claims.compare("toy", values, "seconds", False, "", [("a", "b")])
    assert "6/0/2" in row.statistic and row.verdict == "supported"


def _run(optimiser, alpha, repetition, final):
    seeds = {"n_experiments": 6, "tuning": 2}
    return {
        "optimiser": optimiser,
        "alpha": alpha,
        "step": "linear_anneal",
        "repetition": repetition,
        "config": {"seeds": seeds},
        "summary": {"objective": final},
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
    rows = {r.claim: r for r in claims.h2_semidefinite() + claims.affine_invariance()}
    rows.update({r.claim: r for r in claims.em_equals_newton_step() + claims.decomposition()})
    for claim, row in rows.items():
        if not claim.startswith("("):
            assert row.verdict == "supported", (claim, row.estimate)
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
    monkeypatch.setattr(reproduce, "load_runs", runs)
    best = reproduce.tune_nonlinear(reproduce.SCALES["small"], tmp_path)
    assert best["approximate_newton"] == 48.0 and best["steepest"] == 0.0001 / 8
    grown = [a for name, a in swept if name == "approximate_newton"]
    assert grown == [1, 6, 12, 18, 24, 48, 96]
    assert len(swept) == len(set(swept))  # no scale is run twice


def test_the_tetris_claim_rows_carry_the_paired_t_verdicts(monkeypatch):
    from pgn.experiments import tetris_claim
    from tests.test_tetris_claim import values

    monkeypatch.setattr(tetris_claim, "scores", lambda sweep: values(2.0, 0.1))
    rows = claims.tetris_claim_rows(None)
    assert len(rows) == 6 and {r.verdict for r in rows} == {"supported"}
    assert rows[0].claim == "approximate Newton beats steepest ascent"
    assert rows[0].experiment == "Tetris (tetris_claim), iteration 12" and rows[0].estimate == "2"
    monkeypatch.setattr(tetris_claim, "scores", lambda sweep: values(2.0, 0.1, repetitions=16))
    rows = claims.tetris_claim_rows(None)
    assert len(rows) == 12 and [r.n for r in rows] == ["16"] * 6 + ["4"] * 6
    assert rows[6].experiment == "Tetris (tetris_claim, repetitions 12 on alone), iteration 12"
    variant = claims.STUDIES["tetris_claim_cautious"][1](None)  # named, figure and all
    assert variant[0].experiment == "Tetris (tetris_claim_cautious), iteration 12"
    assert variant[0].figure == "tetris_claim_cautious.png" and rows[0].figure == "tetris_claim.png"


def test_the_tetris_direction_rows_pair_gains_on_policies(tmp_path):
    """8 policies, approximate Newton's gain 0.1 above steepest ascent's at each: 8/0 wins, and
    the finding row reports the median angle to natural gradient."""
    import json

    from pgn.experiments import tetris_directions

    for i in range(8):
        gain = {name: 0.05 * i for name in tetris_directions.COMPARED}
        gain["steepest"] -= 0.1
        record = {"index": i, "gain": gain,
                  "agreement": {"angle/natural-approximate_newton": 1.0 + i,
                                "h2_fisher_residual": 0.01}}  # fmt: skip
        (tmp_path / f"{i}.json").write_text(json.dumps(record))
    rows = claims.tetris_direction_rows(tmp_path)
    steepest = next(r for r in rows if r.claim == "approximate Newton beats steepest ascent")
    assert steepest.verdict == "supported" and "8/0/0" in steepest.statistic
    assert rows[-1].verdict == "reported" and rows[-1].estimate == "4.5 degrees"
    assert claims.tetris_direction_rows(tmp_path / "none") == []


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
