"""The Tetris protocol through the trainer: resume, shared seeds, config errors."""

import json

import pytest

from pgn.trainer.config import ConfigError
from pgn.trainer.loop import train
from tests.test_train import config, history, train_killed_after

TINY = [
    "experiment=tetris_small",
    "iterations=4",
    "env.direction_games=30",
    "env.evaluation_games=30",
    "env.final_games=20",
]


def test_killed_tetris_run_resumes_to_the_same_iterations(tmp_path, monkeypatch):
    reference = train(config(*TINY), tmp_path / "reference")
    train_killed_after(2, config(*TINY), tmp_path / "killed", monkeypatch)
    resumed = train(config(*TINY, "resume=true"), tmp_path / "killed")
    assert resumed["params"] == reference["params"]
    assert resumed["evaluation"] == reference["evaluation"]
    assert history(tmp_path / "killed") == history(tmp_path / "reference")


def test_tetris_logs_the_protocol(tmp_path):
    summary = train(config(*TINY, "optimiser=natural"), tmp_path)
    rows = history(tmp_path)[1:]
    assert len(rows) == 4
    for row in rows:
        assert row["step/unit_step"] in (0.1, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0)
        assert row["step/evaluations"] == 10
        assert row["estimator/games"] == 30 and row["samples/total"] > 0
        # issue 8's diagnostics: the directions' agreement, the effective sample sizes, the curve
        assert 0 <= row["agreement/angle/natural-approximate_newton"] <= 180
        assert row["agreement/h2_fisher_residual"] >= 0
        assert 1 <= row["estimator/ess_h2"] <= 30 and 1 <= row["estimator/ess_fisher"] <= 30
        assert {f"step/score/{a:g}" for a in (0.1, 1.0, 128.0)} <= set(row)
        assert row["step/at_edge"] in (0.0, 1.0)
    assert set(summary["evaluation"]) >= {"gibbs_lines_per_game", "greedy_lines_per_game"}
    assert json.loads((tmp_path / "summary.json").read_text())["objective"] == summary["objective"]


@pytest.mark.parametrize(
    "override, message",
    [
        ("optimiser=em", "it reads Statistics.likelihood, which env=tetris does not provide"),
        ("step=line_search", "the Tetris objective is sampled"),
        ("env.initial=[1.0,2.0]", "needs 21 weights for bertsekas features"),
        ("env.features=tetrominoes", "bertsekas or dellacherie"),
        ("env.backend=spark", "env.backend='spark' is invalid: local or ray"),
        ("env.chunk_games=0", "env.chunk_games=0"),
    ],
)
def test_bad_tetris_config_is_named(tmp_path, override, message):
    with pytest.raises(ConfigError, match=message):
        train(config(*TINY, override), tmp_path)
