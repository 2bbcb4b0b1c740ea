"""The arm's training protocol: the noise protocols hold sigma bit for bit, held parameters
change the direction to the free block's own, a run whose search cannot move stops, and the
report tunes each optimiser's line search and pairs the optimisers on shared instances."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from pgn import directions
from pgn.core.linalg import safeguarded_solve
from pgn.directions.held import held_fixed
from pgn.estimators.exact_gaussian import gaussian
from pgn.experiments.arm import arm_runs, choose, records, report
from pgn.trainer.loop import train
from tests.test_exact_gaussian import instance
from tests.test_train import config

SHORT = ["experiment=arm_small", "env.horizon=30", "seeds.tuning=0", "tensorboard=false"]


def rows(run_dir):
    return [json.loads(line) for line in (run_dir / "history.jsonl").read_text().splitlines()]


@pytest.mark.parametrize("optimiser", ["approximate_newton", "em"])
def test_fixed_noise_keeps_sigma_and_two_phase_releases_it(tmp_path, optimiser):
    step = ["step=fixed"] if optimiser == "em" else ["step.method=wolfe"]
    common = [*SHORT, f"optimiser={optimiser}", *step, "iterations=6"]
    train(config(*common, "env.noise=fixed"), tmp_path / "fixed")
    rho = [r["params"][-1] for r in rows(tmp_path / "fixed")]
    assert rho == [rho[0]] * 7  # bit for bit, iterations 0..6
    train(config(*common, "env.noise=two_phase", "env.noise_release=4"), tmp_path / "two")
    rho = [r["params"][-1] for r in rows(tmp_path / "two")]
    assert rho[:4] == [rho[0]] * 4 and rho[4] != rho[0]  # learned from iteration 4 on
    train(config(*common), tmp_path / "learned")
    assert rows(tmp_path / "learned")[1]["params"][-1] != rho[0]


@pytest.mark.parametrize("name", ["steepest", "natural", "approximate_newton", "newton", "em"])
def test_a_held_parameter_leaves_the_free_blocks_own_direction(name):
    problem, w = instance(horizon=30)
    stats = gaussian(problem, w)
    held, free = torch.tensor([21]), torch.arange(21)
    function = getattr(directions, name)
    base = (lambda s, p: function(s, p)) if name == "em" else (lambda s, p: function(s))
    p = held_fixed(base, stats, w, held, restrict=name != "em").vector
    assert p[21] == 0
    g = stats.gradient[free]
    if name == "steepest":
        torch.testing.assert_close(p[free], g, rtol=0, atol=0)
    elif name == "natural":  # this policy's Fisher has no (K, m) x rho block: nothing changes
        assert stats.fisher[free, 21].abs().max() == 0
        torch.testing.assert_close(p[free], function(stats).vector[free], rtol=1e-10, atol=0)
    elif name == "em":  # the M-step's (K, m): weighted least squares, whatever sigma is
        torch.testing.assert_close(p[free], function(stats, w).vector[free], rtol=0, atol=0)
    else:  # the free block's own (safeguarded) system, not the full solve cut down
        curvature = -(stats.h2 if name == "approximate_newton" else stats.hessian)
        expected, _ = safeguarded_solve(curvature[free][:, free], g, 1e-8)
        torch.testing.assert_close(p[free], expected, rtol=1e-12, atol=0)
        full = function(stats).vector[free]
        assert (full - p[free]).norm() > 1e-3 * full.norm()


def test_a_run_whose_search_cannot_move_stops_and_says_so(tmp_path):
    # a first trial of 1e6 that fails Armijo, and no second evaluation: alpha = 0 at iteration 1
    stall = [*SHORT, "optimiser=approximate_newton", "step.initial=1e6", "iterations=5",
             "step.max_evaluations=1"]  # fmt: skip
    summary = train(config(*stall, "env.noise=fixed"), tmp_path / "stops")
    history = rows(tmp_path / "stops")
    assert summary["stopped"] == {"iteration": 1, "reason": "no_progress"}
    assert len(history) == 2 and history[1]["stopped"] == "no_progress"
    assert summary["iterations"] == 1 and history[1]["params"] == history[0]["params"]
    # before two_phase releases sigma the same stall is not final: the run goes on to it
    summary = train(config(*stall, "env.noise=two_phase", "env.noise_release=3"), tmp_path / "on")
    assert summary["stopped"]["iteration"] >= 3


def test_patience_stops_a_flat_run_at_its_count_and_only_once_sigma_is_free(tmp_path):
    """Natural gradient from arm_small's flat start never raises U (its step is ~U small);
    approximate Newton raises it at every iteration. With patience=P the flat run stops at
    iteration P, its rows until then bit for bit those of the run without patience; the rising
    run is never stopped, even at P = 1; under two_phase the count waits for sigma's release."""
    flat = [*SHORT, "optimiser=natural", "step.method=wolfe", "iterations=12"]
    train(config(*flat), tmp_path / "free")
    free = rows(tmp_path / "free")
    assert all(r["objective/exact"] <= free[0]["objective/exact"] for r in free)
    summary = train(config(*flat, "patience=4"), tmp_path / "patient")
    assert summary["stopped"] == {"iteration": 4, "reason": "patience"}
    patient = rows(tmp_path / "patient")
    assert patient[-1]["stopped"] == "patience"
    untimed = lambda r: {k: v for k, v in r.items() if k != "stopped" and "time" not in k}  # noqa: E731
    assert [untimed(r) for r in patient] == [untimed(r) for r in free[:5]]
    rising = [*SHORT, "optimiser=approximate_newton", "step.method=wolfe", "iterations=8"]
    summary = train(config(*rising, "patience=1"), tmp_path / "rising")
    assert summary["iterations"] == 8 and summary["stopped"] is None
    two_phase = [*flat, "env.noise=two_phase", "env.noise_release=6", "patience=2"]
    summary = train(config(*two_phase), tmp_path / "two_phase")
    assert summary["stopped"] == {"iteration": 6, "reason": "patience"}


def test_patience_tolerance_counts_the_rise_since_u_last_rose_by_more_than_it(tmp_path):
    """Approximate Newton keeps raising U by 1e-3 to 1e-2 of itself an iteration after its first
    20. With patience 3 and a tolerance of 1e-2 the run stops where a plain reading of its
    history without patience says: the first k with U_k within 1e-2 of the U at which it last
    rose by more (counted from there), which is not where 3 single rises below 1e-2 would be."""
    rising = [*SHORT, "optimiser=approximate_newton", "step.method=wolfe", "iterations=60"]
    train(config(*rising), tmp_path / "free")
    values = [r["objective/exact"] for r in rows(tmp_path / "free")]

    def stop(cumulative):
        anchor, flat = values[0], 0
        for k in range(1, len(values)):
            base = anchor if cumulative else values[k - 1]
            if values[k] - base > 1e-2 * abs(base):
                anchor, flat = values[k], 0
            else:
                flat += 1
            if flat >= 3:
                return k
        return None

    expected = stop(cumulative=True)
    assert expected is not None and expected != stop(cumulative=False)
    patient = ["patience=3", "patience_tolerance=1e-2"]
    summary = train(config(*rising, *patient), tmp_path / "patient")
    assert summary["stopped"] == {"iteration": expected, "reason": "patience"}


def tuned(optimiser, search, evaluations, final, cost=1.0):
    """A tuning run's record (pgn.experiments.arm.records); evaluations None: never reached."""
    method, initialisation = search.split(", ")
    return {
        "optimiser": optimiser,
        "search": search,
        "method": method,
        "initialisation": initialisation,
        "reach_evaluations": None if math.isinf(evaluations) else evaluations,
        "total_evaluations": cost,
        "reach_seconds": 1.0,  # seconds do not enter the choice
        "final_ratio": final,
    }


def test_tuning_prefers_more_instances_reached_then_fewer_evaluations_then_a_higher_u():
    inf = math.inf
    runs = [
        *(tuned("natural", "wolfe, double", s, 1.0) for s in (5.0, inf)),  # 1 of 2 reached
        *(tuned("natural", "halving, double", s, 1.0) for s in (9.0, 8.0)),  # 2 of 2, slower
        *(tuned("natural", "cubic, double", s, 1.0) for s in (9.0, 9.0)),  # 2 of 2, slowest
        *(tuned("steepest", "halving, double", inf, 1e-9) for _ in range(2)),
        *(tuned("steepest", "bisection, quadratic", inf, 1e-7) for _ in range(2)),
        *(tuned("diagonal_newton", "bisection, double", inf, 1e-9, 80.0) for _ in range(2)),
        *(tuned("diagonal_newton", "halving, double", inf, 1e-9, 5.0) for _ in range(2)),
    ]
    choices = choose(runs)
    assert choices["natural"]["search"] == "halving, double"
    assert choices["natural"]["reached"] == "2/2" and choices["natural"]["evaluations"] == 8.5
    assert (choices["steepest"]["method"], choices["steepest"]["initialisation"]) == (
        "bisection",
        "quadratic",
    )
    assert choices["diagonal_newton"]["search"] == "halving, double"  # a tie: the cheaper


def test_the_report_tunes_evaluates_and_pairs_on_shared_instances(tmp_path):
    small = [*SHORT, "iterations=4", "seeds.n_experiments=4", "seeds.tuning=2"]
    for optimiser, method in [("approximate_newton", "wolfe"), ("approximate_newton", "halving")]:
        for rep in (2, 3):
            name = f"{optimiser}-{method}-{rep}"
            args = [f"optimiser={optimiser}", f"step.method={method}", f"seeds.repetition={rep}"]
            train(config(*small, *args), tmp_path / "tuning" / name)
    tuning = arm_runs(tmp_path / "tuning")
    choices = choose(records(tuning))
    assert choices["approximate_newton"]["reached"] == "2/2"
    # a run's cost is its objective evaluations: one estimate per iteration plus its search's
    # trials (the trials alone, or the iterations, would rank the searches differently)
    for run in tuning:
        rows = [
            json.loads(line) for line in Path(run["path"], "history.jsonl").read_text().splitlines()
        ]
        assert run["total_evaluations"] == sum(1 + r["step/evaluations"] for r in rows[1:])
    for noise in ("learned", "fixed"):
        for optimiser in ("approximate_newton", "natural", "em"):
            step = "step=fixed" if optimiser == "em" else "step.method=wolfe"
            for rep in (0, 1):
                args = [
                    f"optimiser={optimiser}",
                    step,
                    f"env.noise={noise}",
                    f"seeds.repetition={rep}",
                ]
                train(config(*small, *args), tmp_path / "arm" / f"{noise}-{optimiser}-{rep}")
    text = report(tmp_path / "arm", tmp_path / "out" / "arm", "test", tmp_path / "tuning")
    # each (instance, protocol) is normalised by its own best: the protocols' optima differ
    runs = arm_runs(tmp_path / "arm")
    tops = {(r["repetition"], r["noise"]): 0.0 for r in runs}
    for r in runs:
        key = (r["repetition"], r["noise"])
        tops[key] = max(tops[key], float(np.nanmax(r["ratio"])))
    assert set(tops.values()) == {1.0}
    bests = {k: max(np.nanmax(r["exact"]) for r in runs if (r["repetition"], r["noise"]) == k)
             for k in tops}  # fmt: skip
    assert bests[(0, "learned")] != bests[(0, "fixed")]
    assert "| approximate_newton | wolfe, double | 2/2 |" in text
    assert "| fixed | em | fixed | 2 |" in text
    # the claims pair the runs' records: each protocol's own instances, never reached as None
    from pgn.experiments.claim_rows import family_rows

    found = records(runs)
    assert {(r["noise"], r["optimiser"]) for r in found} >= {
        ("learned", "natural"),
        ("fixed", "em"),
    }
    assert all(r["reach_iteration"] is None or r["reach_iteration"] <= 4 for r in found)
    spec = {"measure": "time_to_target", "tie": 0.0, "noise": "fixed",
            "pairs": [("approximate_newton", "em")]}  # fmt: skip
    (row,) = family_rows("arm_fixed", spec, found, "", "arm")
    assert row.n == "2" and row.verdict == "not testable at this n"
    assert (tmp_path / "out" / "arm.png").stat().st_size > 10_000


def test_a_curvature_that_overflows_ends_a_deterministic_run_and_names_it(tmp_path, monkeypatch):
    """A learned sigma collapsing to 1e-80 makes H1' ~ sigma^-4 infinite: a deterministic run
    ends at the last iteration it could take (no row for the one it could not), a sampled run is
    a named error."""
    from dataclasses import replace

    from pgn.core.linalg import NonFiniteCurvature
    from pgn.directions import registry
    from pgn.trainer.config import RunError

    calls = []
    real = directions.approximate_newton

    def overflowing(stats, floor=1e-8):
        calls.append(1)
        if len(calls) >= 3:
            raise NonFiniteCurvature("safeguarded_solve: the curvature matrix is not finite")
        return real(stats, floor)

    overflowing.needs = real.needs
    registered = registry.DIRECTIONS["approximate_newton"]
    monkeypatch.setitem(
        registry.DIRECTIONS, "approximate_newton", replace(registered, function=overflowing)
    )
    exact = config(*SHORT, "optimiser=approximate_newton", "iterations=6", "env.noise=fixed")
    summary = train(exact, tmp_path / "exact")
    assert summary["stopped"] == {"iteration": 2, "reason": "curvature_not_finite"}
    assert summary["iterations"] == 2 and len(rows(tmp_path / "exact")) == 3
    calls.clear()
    sampled = config("iterations=6", "env.estimator=forward", "step=step_set")  # tabular
    with pytest.raises(RunError, match="iteration 3: safeguarded_solve"):
        train(sampled, tmp_path / "sampled")
