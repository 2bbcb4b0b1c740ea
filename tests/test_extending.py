"""A direction and a step rule defined outside pgn (here) register and train with no other change;
a direction that reads what the task cannot provide is refused by name (docs/extending.md)."""

from dataclasses import dataclass, field

import pytest
import torch

from pgn.core.statistics import Direction, Statistics, needs
from pgn.directions import registry as directions
from pgn.steps import registry as steps
from pgn.steps.base import Evaluation, Step
from pgn.tasks import registry as environments
from pgn.tasks.task import Task, TaskContext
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


@dataclass
class Damping(directions.DirectionOptions):
    """damped_natural's options: its keyword arguments are every key but the name."""

    damping: float = 1e-3

    def check(self) -> None:
        self.require("damping", self.damping >= 0, "must be >= 0")


class Halved:
    """A fixed step of alpha / 2."""

    def __init__(self, alpha: float):
        self.alpha = alpha

    def __call__(self, params, direction, evaluate, **context) -> Step:
        return Step(self.alpha / 2)


@dataclass
class HalvedOptions(steps.StepOptions):
    alpha: float = 1.0

    def build(self, iterations: int) -> Halved:
        return Halved(self.alpha)


@pytest.fixture
def registered(monkeypatch):
    monkeypatch.setitem(directions.DIRECTIONS, "damped_natural", None)
    directions.register("damped_natural", damped_natural, Damping)
    monkeypatch.setitem(steps.STEPS, "halved", None)
    steps.register("halved", HalvedOptions)


def test_a_direction_and_a_step_rule_from_outside_pgn_train(registered, tmp_path):
    cfg = config("optimiser=damped_natural", "optimiser.damping=0.01", "step=halved",
                 "step.alpha=0.5", "iterations=4", "tensorboard=false")  # fmt: skip
    summary = train(cfg, tmp_path / "run")
    rows = history(tmp_path / "run")
    assert [r["step/size"] for r in rows[1:]] == [0.25] * 4
    assert rows[-1]["objective/exact"] > rows[0]["objective/exact"]
    assert summary["iterations"] == 4


def test_a_users_options_are_checked_and_typed_by_name(registered, tmp_path):
    """Its own check names the key; a key of another option is Hydra's error, named."""
    with pytest.raises(ConfigError, match="optimiser.damping=-1.0 is invalid: must be >= 0"):
        train(config("optimiser=damped_natural", "optimiser.damping=-1"), tmp_path / "a")
    with pytest.raises(Exception, match="Could not override 'optimiser.floor'"):
        config("optimiser=damped_natural", "optimiser.floor=0.1")


def test_a_direction_that_reads_what_the_task_lacks_is_refused_by_name(monkeypatch, tmp_path):
    @needs("hessian")
    def full_newton(stats: Statistics) -> Direction:
        return Direction(-torch.linalg.solve(stats.hessian, stats.gradient), 0.0, "", {})

    monkeypatch.setitem(directions.DIRECTIONS, "full_newton", None)
    directions.register("full_newton", full_newton)
    named = "optimiser.name='full_newton' is invalid: it reads Statistics.hessian, which env=tetris"
    with pytest.raises(ConfigError, match=named):
        train(config("env=tetris", "optimiser=full_newton", "step=step_set"), tmp_path)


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


@dataclass
class BanditConfig:
    """A one-state MDP (a bandit) with a Gibbs policy over its arms: the user's own problem."""

    name: str = "bandit"
    rewards: list[float] = field(default_factory=lambda: [1.0, 2.0, 5.0])


def bandit_task(env: BanditConfig, context: TaskContext) -> Task:
    """U(w) = sum_a pi_a r_a with pi = softmax(w); exact: grad U = F r, H2 = -U F, F = diag(pi)
    - pi pi^T (its Fisher), and the Hessian by torch.func."""
    r = torch.tensor(env.rewards, dtype=torch.float64)
    objective = lambda w: torch.softmax(w, 0) @ r  # noqa: E731

    def estimate(w, seed):
        pi = torch.softmax(w, 0)
        fisher = torch.diag(pi) - torch.outer(pi, pi)
        u = pi @ r
        return Statistics(u, fisher @ r, h2=-u * fisher, d2=-u * fisher.diagonal(),
                          fisher=fisher, hessian=torch.func.hessian(objective)(w))  # fmt: skip

    def evaluate(w, seed=None):
        return Evaluation(objective(w).item(), gradient=torch.func.grad(objective)(w))

    initial = torch.zeros(len(env.rewards), dtype=torch.float64)
    return Task(initial, estimate, evaluate, lambda w: objective(w).item(), deterministic=True)


def test_a_users_own_problem_registers_and_trains(monkeypatch, tmp_path):
    monkeypatch.setitem(environments.ENVIRONMENTS, "bandit", None)
    environments.register("bandit", BanditConfig, bandit_task)
    cfg = config("env=bandit", "env.rewards=[1,2,8]", "optimiser=approximate_newton",
                 "iterations=5", "tensorboard=false")  # fmt: skip
    train(cfg, tmp_path / "run")
    rows = history(tmp_path / "run")
    assert [r["objective/exact"] for r in rows] == sorted(r["objective/exact"] for r in rows)
    assert rows[-1]["objective/exact"] > 7.5  # most of the way from 11/3 to the best arm's 8
    with pytest.raises(Exception, match="Key 'colour' not in 'BanditConfig'"):
        train(config("env=bandit", "+env.colour=1"), tmp_path / "typo")
