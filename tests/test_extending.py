"""A direction and a step rule defined outside pgn (here) register and train with no other change;
a direction that reads what the task cannot provide is refused by name (docs/extending.md)."""

import pytest
import torch

from pgn.core.statistics import Direction, Statistics, needs
from pgn.directions import registry as directions
from pgn.steps import registry as steps
from pgn.steps.base import Step
from pgn.trainer.callbacks import Callback
from pgn.trainer.config import ConfigError
from pgn.trainer.loop import train
from tests.test_train import config, history


@needs("fisher")
def damped_natural(stats: Statistics, damping: float) -> Direction:
    """(G + damping I)^-1 grad U."""
    eye = torch.eye(len(stats.gradient), dtype=stats.gradient.dtype)
    p = torch.linalg.solve(stats.fisher + damping * eye, stats.gradient)
    return Direction(p, (stats.gradient @ p).item(), "damped_natural", {})


class Halved:
    """A fixed step of alpha / 2 (a rule reads the step config through its builder)."""

    def __init__(self, alpha: float):
        self.alpha = alpha

    def __call__(self, params, direction, evaluate, **context) -> Step:
        return Step(self.alpha / 2)


@pytest.fixture
def registered(monkeypatch):
    monkeypatch.setitem(directions.DIRECTIONS, "damped_natural", None)
    directions.register("damped_natural", damped_natural, lambda o: {"damping": o.floor * 1e6})
    monkeypatch.setitem(steps.STEPS, "halved", None)
    steps.register("halved", lambda step, iterations: Halved(step.alpha))


def test_a_direction_and_a_step_rule_from_outside_pgn_train(registered, tmp_path):
    cfg = config("optimiser.name=damped_natural", "step.name=halved", "step.alpha=0.5",
                 "iterations=4", "tensorboard=false")  # fmt: skip
    summary = train(cfg, tmp_path / "run")
    rows = history(tmp_path / "run")
    assert [r["step/size"] for r in rows[1:]] == [0.25] * 4
    assert rows[-1]["objective/exact"] > rows[0]["objective/exact"]
    assert summary["iterations"] == 4


def test_a_direction_that_reads_what_the_task_lacks_is_refused_by_name(monkeypatch, tmp_path):
    @needs("hessian")
    def full_newton(stats: Statistics) -> Direction:
        return Direction(-torch.linalg.solve(stats.hessian, stats.gradient), 0.0, "", {})

    monkeypatch.setitem(directions.DIRECTIONS, "full_newton", None)
    directions.register("full_newton", full_newton)
    named = "optimiser.name='full_newton' is invalid: it reads Statistics.hessian, which env=tetris"
    with pytest.raises(ConfigError, match=named):
        train(config("env=tetris", "optimiser.name=full_newton", "step=step_set"), tmp_path)


def test_a_direction_that_declares_no_needs_cannot_register():
    with pytest.raises(ValueError, match="declares no needs"):
        directions.register("bare", lambda stats: None)


class Recorder(Callback):
    """A user's logger: every event it sees, in order."""

    def __init__(self):
        self.events = []

    def start(self, run_dir, rows, provenance):
        self.events.append(("start", [r["iteration"] for r in rows]))

    def row(self, run_dir, row):
        self.events.append(("row", row["iteration"]))

    def end(self, run_dir, summary, iteration):
        self.events.append(("end", iteration, summary is not None))


def test_a_users_callback_sees_every_row_once_across_a_resume(tmp_path):
    first, second = Recorder(), Recorder()
    train(config("iterations=2", "tensorboard=false"), tmp_path / "run", callbacks=[first])
    extended = config("iterations=4", "tensorboard=false", "resume=true")
    train(extended, tmp_path / "run", callbacks=[second])
    assert first.events == [("start", [0]), ("row", 1), ("row", 2), ("end", 2, True)]
    assert second.events == [("start", [0, 1, 2]), ("row", 3), ("row", 4), ("end", 4, True)]
