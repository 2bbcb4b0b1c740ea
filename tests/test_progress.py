"""Progress reporting: the sweep-level bar counts a sweep's runs, and the bar over a Tetris
iteration's games (which plays them in chunks) changes no number."""

import io
import json

from omegaconf import OmegaConf

from pgn.trainer import sweep_progress
from pgn.trainer.loop import train
from tests.test_tetris_train import TINY
from tests.test_train import config, history


def test_sweep_size_counts_the_jobs_of_the_overrides():
    overrides = ["optimiser=steepest,natural", "seeds.repetition=range(0,3)", "iterations=5"]
    assert sweep_progress.sweep_size(overrides) == 6
    assert sweep_progress.sweep_size(["iterations=5"]) == 1


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_the_sweep_bar_counts_finished_runs(tmp_path, monkeypatch):
    for job in ("a=1", "a=2"):
        (tmp_path / job).mkdir()
        (tmp_path / job / "summary.json").write_text(json.dumps({}))
    terminal = Terminal()
    monkeypatch.setattr(sweep_progress.sys, "stderr", terminal)
    monkeypatch.setattr(sweep_progress, "POLL_SECONDS", 0.01)
    cfg = OmegaConf.create(
        {
            "progress": True,
            "hydra": {"overrides": {"task": ["a=1,2,3"]}, "sweep": {"dir": str(tmp_path)}},
        }
    )
    callback = sweep_progress.SweepProgress()
    callback.on_multirun_start(cfg)
    callback.on_multirun_end(cfg)
    assert "2/3" in terminal.getvalue()
    quiet = Terminal()
    monkeypatch.setattr(sweep_progress.sys, "stderr", quiet)
    cfg.progress = False
    callback.on_multirun_start(cfg)
    callback.on_multirun_end(cfg)
    assert quiet.getvalue() == ""


def test_the_games_bar_changes_no_number(tmp_path):
    shown = train(config(*TINY, "progress=true"), tmp_path / "shown")
    silent = train(config(*TINY, "progress=false"), tmp_path / "silent")
    assert shown["params"] == silent["params"] and shown["evaluation"] == silent["evaluation"]
    strip = lambda rows: [{k: v for k, v in r.items() if not k.startswith("time/")} for r in rows]  # noqa: E731
    assert strip(history(tmp_path / "shown")) == strip(history(tmp_path / "silent"))
