"""pgn.experiments.compare (issue 10): the report's paired comparisons on known results, a
comparison that resumes from its results file, and the pgn side on a tiny budget."""

import json

import pytest

from pgn.experiments import compare
from pgn.trainer.provenance import code


def rows(method, returns, env="CartPole-v1"):
    return [
        {
            "env": env,
            "method": method,
            "seed": s,
            "steps": 1000,
            "seconds": 2.0,
            "return": r,
            "stderr": 1.0,
        }
        for s, r in enumerate(returns)
    ]


def test_the_report_pairs_approximate_newton_with_each_method_on_seeds():
    """8 seeds: approximate Newton beats PPO on all 8 (sign p = 2/256, Holm x 2), loses to TRPO
    on 5 of 8 (inconclusive); the table's means and the paired medians are the known ones."""
    ours = [100, 110, 120, 130, 140, 150, 160, 170]
    results = [
        *rows("approximate_newton_cg", ours),
        *rows("PPO", [r - 10 - s for s, r in enumerate(ours)]),
        *rows("TRPO", [r + (5 if s < 5 else -5) for s, r in enumerate(ours)]),
    ]
    text = compare.report(results, 1000, reference="approximate_newton_cg")
    # mean ± s.e. (24.49 / sqrt 8), range, steps, seconds per 100k steps (2 s per 1,000)
    line = (
        "| CartPole-v1 | approximate_newton_cg | 8 | 135.0 ± 8.7 | 100.0 .. 170.0 | 1,000 | 200 |"
    )
    assert line in text
    ppo = next(line for line in text.splitlines() if "approximate_newton_cg - PPO" in line)
    assert "| 8-0 | 0.00781 |" in ppo and "| 0.0156 | supported |" in ppo
    assert "+13.5 [" in ppo  # the median of 10..17
    trpo = next(line for line in text.splitlines() if "approximate_newton_cg - TRPO" in line)
    assert "| 3-5 |" in trpo and trpo.endswith("| inconclusive |")


def test_a_comparison_resumes_from_its_results_and_runs_nothing_twice(tmp_path, monkeypatch):
    done = [*rows("approximate_newton_cg", [1.0, 2.0]), *rows("steepest", [0.5, 0.5])]
    (tmp_path / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in done))
    monkeypatch.setattr(compare, "pgn_run", lambda *a: pytest.fail("re-ran a finished run"))
    results = compare.run(
        ["CartPole-v1"], range(2), 1000, ["approximate_newton_cg", "steepest"], 4, tmp_path
    )
    assert sorted((r["method"], r["seed"]) for r in results) == sorted(
        (r["method"], r["seed"]) for r in done
    )


def test_the_pgn_side_runs_to_its_budget_two_at_a_time_and_is_evaluated(tmp_path):
    """Two seeds in two spawned processes: each run stops at its budget, with its curve (one
    point an iteration, steps rising to the row's) and the figure drawn from the curves."""
    results = compare.run(["CartPole-v1"], range(2), 1500, ["steepest"], 4, tmp_path, jobs=2)
    assert [row["seed"] for row in results] == [0, 1]
    for row in results:
        assert row["steps"] >= 1500 and row["return"] > 0 and row["seconds"] > 0
        run_dir = tmp_path / "CartPole-v1" / "steepest" / str(row["seed"])
        summary = json.loads((run_dir / "summary.json").read_text())
        assert summary["stopped"]["reason"] == "samples_budget"
        curve = json.loads((run_dir / "curve.json").read_text())
        steps = [point[0] for point in curve]
        assert steps[-1] == row["steps"] and steps == sorted(set(steps))
    assert results[0]["return"] != results[1]["return"]  # the seeds differ
    for row in results:  # each record names the code that trained it
        assert row["commit"] == code()["commit"] and row["commits"] == [row["commit"]]
        assert row["dirty"] == code()["dirty"]
    compare.figure(results, tmp_path, 1500, tmp_path / "curves.png")
    assert (tmp_path / "curves.png").stat().st_size > 0


def test_the_shifted_rewards_run_only_where_rewards_can_be_negative():
    methods = list(compare.PGN)
    assert compare.SHIFTED not in compare.methods_for("CartPole-v1", methods)
    assert compare.SHIFTED in compare.methods_for("Pendulum-v1", methods)
    # Pendulum's worst step: angle pi, speed 8, torque 2
    assert compare.FLOORS["Pendulum-v1"] == pytest.approx(16.2736044, rel=1e-9)


def test_a_curve_is_the_mean_of_the_episodes_in_the_window_carried_forward():
    curve = [(10, 1.0), (20, 3.0), (50, 10.0)]
    values = compare.smoothed(curve, [5, 20, 40, 60], window=25)
    assert values[0] != values[0]  # nothing yet: NaN
    assert list(values[1:]) == [2.0, 3.0, 10.0]


def test_unknown_methods_are_named():
    with pytest.raises(SystemExit, match="unknown methods"):
        compare.main(["--methods", "A2C", "--out", "/nonexistent"])


def test_a_failed_run_is_named_after_the_others_ran(tmp_path, monkeypatch):
    def one(env_id, method, seed, budget, episodes, out):
        if seed == 0:
            raise SystemExit("compare: the pgn run failed: pgn ...")
        return rows(method, [0.0, 1.0])[seed]

    monkeypatch.setattr(compare, "run_one", one)
    with pytest.raises(SystemExit, match=r"1 runs failed: \('CartPole-v1', 'steepest', 0\)"):
        compare.run(["CartPole-v1"], range(2), 1000, ["steepest"], 4, tmp_path)
    kept = (tmp_path / "results.jsonl").read_text().splitlines()
    assert [json.loads(line)["seed"] for line in kept] == [1]


def test_every_invocations_wall_time_is_kept_a_failed_ones_too(tmp_path, monkeypatch):
    """wall_seconds.json sums the invocations that worked on a directory: written after each
    finished run (so a killed invocation keeps its time up to its last run) and when the
    invocation ends, however it ends; the next invocation adds its own."""
    clock = tmp_path / "wall_seconds.json"
    seen = []

    def one(env_id, method, seed, budget, episodes, out):
        if seed == 1:
            seen.append(json.loads(clock.read_text()))  # written after seed 0's row
            if len(seen) == 1:
                raise SystemExit("compare: the pgn run failed: pgn ...")
        row = rows(method, [0.0, 1.0])[seed]
        run_dir = out / env_id / compare.directory_name(method) / str(seed)
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "curve.json").write_text(json.dumps([[100, 10.0], [900, 30.0]]))
        return row

    monkeypatch.setattr(compare, "run_one", one)
    args = ["--envs", "CartPole-v1", "--seeds", "2", "--budget", "1000", "--jobs", "1",
            "--methods", "steepest", "--reference", "steepest", "--out", str(tmp_path)]  # fmt: skip
    with pytest.raises(SystemExit, match="1 runs failed"):
        compare.main(args)
    first = json.loads(clock.read_text())
    assert 0 < seen[0] < first  # and again at the failure
    compare.main(args)  # seed 1 runs now, before this invocation has written the clock
    assert seen[1] == first and json.loads(clock.read_text()) > first


def test_every_methods_directory_is_a_name_hydra_accepts():
    names = [compare.directory_name(m) for m in [*compare.PGN, *compare.PEERS]]
    assert all(set(name) <= set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.-")
               for name in names)  # fmt: skip
    assert len(set(names)) == len(names)


def test_the_figure_reads_each_methods_curves_from_its_run_directory(tmp_path):
    results = rows(compare.SHIFTED, [1.0, 2.0], env="Acrobot-v1")
    for r in results:
        run_dir = tmp_path / "Acrobot-v1" / compare.directory_name(r["method"]) / str(r["seed"])
        run_dir.mkdir(parents=True)
        (run_dir / "curve.json").write_text(json.dumps([[100, -500.0], [900, -300.0]]))
    compare.figure(results, tmp_path, 1000, tmp_path / "curves.png")
    assert (tmp_path / "curves.png").stat().st_size > 0


def test_publish_writes_the_report_its_figure_and_the_rows_it_read(tmp_path, monkeypatch):
    """--publish DIR: DIR/NAME.md, DIR/NAME.png and DIR/data/NAME.jsonl, the rows of the
    report in (environment, method, seed) order, whatever order results.jsonl holds them in."""
    done = [*rows("steepest", [0.5, 0.4]), *rows("approximate_newton_cg", [1.0, 2.0])]
    out, publish = tmp_path / "out", tmp_path / "docs"
    for r in done:
        run_dir = out / "CartPole-v1" / compare.directory_name(r["method"]) / str(r["seed"])
        run_dir.mkdir(parents=True)
        (run_dir / "curve.json").write_text(json.dumps([[100, 10.0], [900, 30.0]]))
    (out / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in done))
    monkeypatch.setattr(compare, "pgn_run", lambda *a: pytest.fail("re-ran a finished run"))
    compare.main(["--envs", "CartPole-v1", "--seeds", "2", "--budget", "1000", "--methods",
                  "approximate_newton_cg", "steepest", "--reference", "approximate_newton_cg",
                  "--out", str(out), "--publish", str(publish), "--name", "x"])  # fmt: skip
    assert (publish / "x.md").read_text() == (out / "x.md").read_text()
    assert (publish / "x.png").stat().st_size > 0
    published = [json.loads(line) for line in (publish / "data/x.jsonl").read_text().splitlines()]
    assert published == [*done[2:], *done[:2]]


def test_a_runs_step_diagnostics_and_their_table(tmp_path):
    from pgn.experiments.run_diagnostics import diagnostics, diagnostics_table

    def row(k, size, backtracks, slope, norm, gradient, negative):
        return {"iteration": k, "step/size": size, "step/backtracks": backtracks,
                "direction/slope": slope, "direction/norm": norm, "gradient/norm": gradient,
                "direction/negative_curvature": negative}  # fmt: skip

    rows = [
        {"iteration": 0},
        row(1, 0.5, 2.0, 3.0, 2.0, 3.0, 0.0),
        row(2, 0.0, 10.0, 1.0, 1.0, 2.0, 1.0),
    ]
    (tmp_path / "history.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    found = diagnostics(tmp_path)
    assert found == {
        "zero_steps": 0.5,
        "backtracks": 6.0,
        "negative_curvature": 0.5,
        "cosine_to_gradient": 0.5,
    }  # fmt: skip  (3 / 6 and 1 / 2)
    table = diagnostics_table([{"env": "E", "method": "m", "diagnostics": found}])
    assert table[-1] == "| E | m | 0.500 | 6.000 | 0.500 | 0.500 |"


def test_late_returns_average_the_budgets_fourth_fifth_and_the_rest():
    """Budget 100: points at steps 60 (before the window), 70, 80 | 90, 105 (past the budget,
    the pgn iteration that crossed it, counts in the last window)."""
    from pgn.experiments.learning_at_budget import late_returns

    curve = [[10, -9.0], [60, -7.0], [70, -6.0], [80, -4.0], [90, -2.0], [105, 0.0]]
    assert late_returns(curve, 100) == [-5.0, -1.0]
    assert late_returns([[10, 1.0], [90, 2.0]], 100) is None  # the fourth fifth holds no point
    assert late_returns([], 100) is None


def test_the_late_table_gives_each_methods_rise_with_its_standard_error():
    from pgn.experiments.learning_at_budget import late_table

    results = [{"env": "E", "method": "m", "late": late} for late in ([1.0, 2.0], [1.0, 4.0])]
    assert late_table(results)[-1] == "| E | m | 2 | 1.0 | 3.0 | +2.0 ± 1.0 |"
    assert late_table([{"env": "E", "method": "m"}]) == []  # rows from before: no table
    ended_none = late_table([*results, {"env": "E", "method": "n"}])  # no episode ended late
    assert ended_none[-1] == "| E | n | 0 | - | - | - |"


def test_rows_written_before_their_fields_get_them_from_the_run_directories(tmp_path):
    """A peer's row gets its late returns from curve.json, a pgn row its diagnostics too; a row
    whose run directory is gone keeps what it had."""
    done = {(r["env"], r["method"], r["seed"]): r
            for r in [*rows("steepest", [1.0, 2.0]), *rows("TRPO", [1.0])]}  # fmt: skip
    for method, seed in (("steepest", 0), ("TRPO", 0)):
        run_dir = tmp_path / "CartPole-v1" / compare.directory_name(method) / str(seed)
        run_dir.mkdir(parents=True)
        (run_dir / "curve.json").write_text(json.dumps([[700, 1.0], [900, 3.0]]))
    history = tmp_path / "CartPole-v1" / "steepest" / "0" / "history.jsonl"
    history.write_text(json.dumps({"iteration": 0}) + "\n" + json.dumps({"step/size": 0.0}))
    results_file = tmp_path / "results.jsonl"
    compare.backfill(done, tmp_path, results_file, 1000)
    lines = results_file.read_text().splitlines()
    written = {(r["method"], r["seed"]): r for r in map(json.loads, lines)}
    assert written["TRPO", 0]["late"] == [1.0, 3.0] and "diagnostics" not in written["TRPO", 0]
    assert written["steepest", 0]["diagnostics"] == {"zero_steps": 1.0}
    assert written["steepest", 0]["late"] == [1.0, 3.0]
    assert "late" not in written["steepest", 1] and "diagnostics" not in written["steepest", 1]


def test_holm_across_environments_is_one_family():
    """Each environment alone: Holm p = the sign test's p; one family over both: adjusted."""
    rows = [{"env": env, "method": method, "seed": s, "steps": 100, "seconds": 1.0,
             "return": float(s) + (1.0 if method == "a" and (s < 9 or env == "E1") else 0.0)}
            for env in ("E1", "E2") for method in ("a", "b") for s in range(10)]  # fmt: skip
    alone = compare.report(rows, 100, reference="a", holm="methods")
    family = compare.report(rows, 100, reference="a", holm="environments")
    cells = lambda text: [line.split(" | ")[-2] for line in text.splitlines()  # noqa: E731
                          if line.startswith("| E") and " - b " in line]  # fmt: skip
    assert cells(alone) == ["0.00195", "0.00391"]  # 10-0 and 9-0 (one tie): 2 / 2^10, 2 / 2^9
    assert cells(family) == ["0.00391", "0.00391"]  # Holm over both: 2 x 2 / 2^10, then 2 / 2^9
