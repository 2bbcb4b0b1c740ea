"""pgn.experiments.tetris_directions (issue 8, item 2): policies spread in log(lines), alpha*
chosen on one half of common games and scored on the other, and the paired report."""

import math

import numpy as np
import pytest

from pgn.directions.agreement import COMPARED
from pgn.envs.tetris.games import game_seeds, play
from pgn.experiments import tetris_directions as study


def fake_runs(lines_per_run):
    """load_runs-shaped runs: row k's estimate measured at the params of row k - 1."""
    return [
        {"path": f"run{r}", "params": [[float(k)] for k in range(len(lines) + 1)],
         "estimate": np.array([np.nan, *lines]), "summary": None}
        for r, lines in enumerate(lines_per_run)
    ]  # fmt: skip


def test_policies_spread_evenly_in_log_lines_each_once(monkeypatch):
    lines = [1.0, 2.0, 5.0, 10.0, 30.0, 100.0, 300.0, 1000.0, 2000.0]
    monkeypatch.setattr(study, "load_runs", lambda sweep: fake_runs([lines[:5], lines[5:]]))
    chosen = study.pick_policies(None, 4)
    # targets evenly spaced in log(1 + lines): 0.69, 2.99, 5.30, 7.60
    assert [c["lines"] for c in chosen] == [1.0, 30.0, 300.0, 2000.0]
    # the estimate of row k belongs to the params of row k - 1
    assert chosen[0]["params"] == [0.0] and chosen[0]["source"] == ["run0", 0]
    assert chosen[-1]["source"] == ["run1", 3]
    with pytest.raises(SystemExit, match="9 policies found, 10 asked for"):
        study.pick_policies(None, 10)


def test_a_finished_runs_final_policy_is_a_candidate(monkeypatch):
    runs = fake_runs([[1.0, 2.0]])
    runs[0]["summary"] = {"params": [9.0], "objective": 50.0, "iterations": 2}
    monkeypatch.setattr(study, "load_runs", lambda sweep: runs)
    chosen = study.pick_policies(None, 3)
    assert chosen[-1] == {"params": [9.0], "lines": 50.0, "source": ["run0", 2]}


def test_a_policy_is_scored_on_held_out_games_with_common_random_numbers():
    """At a weak Tetris policy (holes -1, wall 0) with few games: the start's score is w's own
    on the scoring games; each alpha* is the best on the first half, and the gain is measured
    on the second half at that alpha*."""
    w = [0.0] * 20 + [-1.0]
    record = study.measure({"params": w, "source": ["x", 0]}, 0, 30, 40, threads=1)
    seeds = [int(np.random.SeedSequence([study.MASTER, 0, b]).generate_state(1)[0])
             for b in range(3)]  # fmt: skip
    lines = play(np.array(w), game_seeds(seeds[2], 80), mode="gibbs").lines.astype(float)
    assert record["start"] == [lines[:40].mean(), lines[40:].mean()]
    assert set(record["gain"]) == set(COMPARED)
    for name in COMPARED:
        scores = np.array(record["scores"][name])
        best = int(np.argmax(scores[:, 0]))
        assert record["chosen"][name] == study.STEPS[best]
        expected = math.log((1 + scores[best, 1]) / (1 + record["start"][1]))
        assert record["gain"][name] == pytest.approx(expected, rel=1e-12)
        assert 0 <= record["noise"][name] <= 180


def test_the_report_pairs_approximate_newton_with_each_direction():
    """8 policies where approximate Newton gains 0.1 more than steepest at every one: 8-0."""
    records = []
    for i in range(8):
        gain = {name: 0.05 * i for name in COMPARED}
        gain["steepest"] -= 0.1
        records.append({
            "index": i, "lines": 10.0 * (i + 1), "gain": gain,
            "noise": {name: 40.0 for name in COMPARED},
            "chosen": {name: study.STEPS[-1] if i < 3 else 2.0 for name in COMPARED},
            "agreement": {"angle/natural-approximate_newton": 2.0, "h2_fisher_residual": 0.03},
            "ess_h2": 700.0, "ess_fisher": 2000.0,
        })  # fmt: skip
    text = study.report(records, "settings")
    row = next(line for line in text.splitlines() if "approximate_newton - steepest" in line)
    assert "| 8-0 |" in row and row.endswith("| supported |")
    natural = next(line for line in text.splitlines() if "approximate_newton - natural" in line)
    assert "| 0-0 |" in natural and natural.endswith("| not testable at this n |")
    assert "| 3/8 |" in text  # alpha* at the top of the set
