"""pgn.experiments.compare (issue 10): the report's paired comparisons on known results, a
comparison that resumes from its results file, and the pgn side on a tiny budget."""

import json

import pytest

from pgn.experiments import compare


def rows(method, returns, env="CartPole-v1"):
    return [
        {"env": env, "method": method, "seed": s, "steps": 1000, "return": r, "stderr": 1.0}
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
    text = compare.report(results, 1000)
    assert "| CartPole-v1 | approximate_newton_cg | 8 | 135.0 | 100.0 .. 170.0 | 1,000 |" in text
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
        ["CartPole-v1"], 2, 1000, ["approximate_newton_cg", "steepest"], 4, tmp_path
    )
    assert sorted((r["method"], r["seed"]) for r in results) == sorted(
        (r["method"], r["seed"]) for r in done
    )


def test_the_pgn_side_runs_to_its_budget_and_is_evaluated(tmp_path):
    results = compare.run(["CartPole-v1"], 1, 1500, ["steepest"], 4, tmp_path)
    (row,) = results
    assert row["steps"] >= 1500 and row["return"] > 0
    summary = json.loads((tmp_path / "CartPole-v1" / "steepest" / "0" / "summary.json").read_text())
    assert summary["stopped"]["reason"] == "samples_budget"


def test_unknown_methods_are_named():
    with pytest.raises(SystemExit, match="unknown methods"):
        compare.main(["--methods", "A2C", "--out", "/nonexistent"])
