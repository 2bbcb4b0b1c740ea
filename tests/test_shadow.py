"""Shadow directions (pgn.trainer.shadow): computed from each iteration's own statistics, sized
by the run's own rule, logged and never taken."""

import json
import math

import pytest
import torch

from pgn.core.linalg import NonFiniteCurvature
from pgn.core.statistics import Direction
from pgn.steps.base import Step
from pgn.trainer import shadow
from pgn.trainer.config import ConfigError
from pgn.trainer.loop import train
from tests.test_step_batches import STEPS, rows
from tests.test_train import config

GN = ["optimiser.curvature=gauss_newton", "iterations=3"]
NATURAL = "{name: natural_cg, cg_iterations: 5, cg_damping: 0.1}"
ITSELF = "{name: approximate_newton_cg, cg_iterations: 5, cg_damping: 0.1, curvature: gauss_newton}"


def shadowed(tmp_path, name, *shadows):
    train(config(*STEPS, *GN, f"+shadow={{{', '.join(shadows)}}}"), tmp_path / name)
    return rows(tmp_path / name)


def test_shadows_change_no_number_of_the_run(tmp_path):
    """The rows of a shadowed run are the unshadowed run's plus shadow/* keys, bit for bit."""
    train(config(*STEPS, *GN), tmp_path / "alone")
    alone = rows(tmp_path / "alone")
    found = shadowed(tmp_path, "shadowed", f"natural: {NATURAL}")
    assert [{k: v for k, v in r.items() if not k.startswith("shadow/")} for r in found] == alone
    assert all("shadow/natural/surrogate_gain" in r for r in found[1:])


def test_the_runs_own_direction_as_a_shadow_is_its_own_step(tmp_path):
    """A shadow with the run's own optimiser gets the run's step: its size, exact KL and
    surrogate gain, an angle of 0 and a metric cosine of 1; its first-order gain is
    step/size x direction/slope."""
    found = shadowed(tmp_path, "itself", f"itself: {ITSELF}")
    for r in found[1:]:
        assert r["shadow/itself/size"] == r["step/size"]
        assert r["shadow/itself/kl"] == r["step/kl"]
        assert r["shadow/itself/surrogate_gain"] == r["step/surrogate_gain"]
        assert r["shadow/itself/gain_linear"] == r["step/size"] * r["direction/slope"]
        assert r["shadow/itself/angle"] == pytest.approx(0.0, abs=1e-5)
        assert r["shadow/itself/metric_cosine"] == pytest.approx(1.0, abs=1e-12)


def test_another_directions_shadow_reports_its_own_step_and_angle(tmp_path):
    """Natural gradient beside approximate Newton: another direction (0 < angle < 180, metric
    cosine below 1), stepped within the trust region (its exact KL <= max_kl when accepted),
    and its first-order gain is its size times its slope."""
    found = shadowed(tmp_path, "natural", f"natural: {NATURAL}")
    max_kl = json.loads(json.dumps(config(*STEPS).step.max_kl))
    for r in found[1:]:
        key = "shadow/natural/"
        assert 0 < r[key + "angle"] < 180 and -1 <= r[key + "metric_cosine"] < 1 - 1e-9
        assert r[key + "gain_linear"] == pytest.approx(r[key + "size"] * r[key + "slope"])
        if r[key + "reason"] == "accepted":
            assert r[key + "kl"] <= max_kl and r[key + "surrogate_gain"] > 0
        assert math.isfinite(r[key + "kl_curvature"])


def test_a_shadow_needs_a_rule_that_draws_no_samples_and_known_keys(tmp_path):
    with pytest.raises(ConfigError, match="shadow=.*needs a step rule that draws no samples"):
        train(config("optimiser=natural", "+shadow={n: {name: natural}}"), tmp_path / "a")
    with pytest.raises(ConfigError, match="shadow.n.cg_dampin is invalid"):
        train(config(*STEPS, "+shadow={n: {name: natural_cg, cg_dampin: 0.1}}"), tmp_path / "b")
    with pytest.raises(ConfigError, match=r"shadow.n='natural_cg' is invalid: .*\{name: natu"):
        train(config(*STEPS, "+shadow.n=natural_cg"), tmp_path / "d")
    with pytest.raises(ConfigError, match="shadow.n.name='nat' is invalid: must be one of"):
        train(config(*STEPS, "+shadow={n: {name: nat}}"), tmp_path / "c")


def test_the_metric_cosine_is_taken_in_the_rules_metric():
    """p = (1, 0), q = (1, 1), M = diag(1, 9): q.Mp / sqrt(q.Mq p.Mp) = 1 / sqrt(10), where the
    Euclidean cosine is 1 / sqrt(2) and the angle 45 degrees; the first-order gain is the
    shadow's step size times its slope."""
    p, q = torch.tensor([1.0, 0.0], dtype=torch.float64), torch.tensor([1.0, 1.0]).double()
    metric = lambda v: torch.tensor([1.0, 9.0], dtype=torch.float64) * v  # noqa: E731
    choose = lambda stats, params, held: Direction(q, 0.5, "q", {})  # noqa: E731
    size = lambda direction: Step(2.0, info={"kl": 0.01}, reason="accepted")  # noqa: E731
    out = shadow.row({"q": choose}, None, None, None, Direction(p, 1.0, "p", {}), size, metric)
    assert out["shadow/q/metric_cosine"] == pytest.approx(1 / math.sqrt(10), abs=1e-12)
    assert out["shadow/q/angle"] == pytest.approx(45.0, abs=1e-9)
    assert (out["shadow/q/gain_linear"], out["shadow/q/kl"]) == (1.0, 0.01)
    assert "shadow/q/metric_cosine" not in shadow.row(
        {"q": choose}, None, None, None, Direction(p, 1.0, "p", {}), size, None
    )


def test_a_shadow_without_a_finite_curvature_is_logged_and_the_run_goes_on():
    def choose(stats, params, held):
        raise NonFiniteCurvature("H2 holds inf")

    p = torch.tensor([1.0, 0.0], dtype=torch.float64)
    out = shadow.row({"q": choose}, None, None, None, Direction(p, 1.0, "p", {}), None, None)
    assert out == {"shadow/q/reason": "curvature_not_finite"}
