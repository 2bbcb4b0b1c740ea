"""The nonlinear system: hand-computed steps, and EM = approximate Newton with alpha = 1 on it."""

import math

import pytest
import torch

from pgn import directions
from pgn.core.seeds import generator
from pgn.envs.nonlinear import NonlinearSystem
from pgn.estimators import ForwardSampling
from pgn.policies import PerturbationPolicy
from pgn.trainer.loop import train
from tests.test_train import config

f64 = torch.float64


def test_dynamics_against_hand_computed_steps():
    plant = NonlinearSystem(noise=0.0)
    s = torch.tensor([[0.2, 1.0], [0.0, 0.05]], dtype=f64)
    u = torch.tensor([0.0, math.log(3.0)], dtype=f64)  # sigmoid(log 3) = 3/4
    following, reward = plant.step(s, u, generator(0))
    torch.testing.assert_close(following[0], torch.tensor([0.2, 1.0 - 0.02], dtype=f64))
    torch.testing.assert_close(following[1], torch.tensor([0.25, 0.05 - 0.025], dtype=f64))
    assert reward.tolist() == [0.0, 1.0]  # |(0, 0.05)| <= 0.1: rewarded on the state left
    torch.testing.assert_close(plant.observe(s)[0], torch.tensor([1.0, 0.2], dtype=f64))


def test_one_kappa_enters_both_components():
    plant = NonlinearSystem(noise=0.02)
    s = torch.zeros(1000, 2, dtype=f64)
    following, _ = plant.step(s, torch.zeros(1000, dtype=f64), generator(1))
    kappa = following[:, 0]
    torch.testing.assert_close(following[:, 1], -0.1 * kappa + kappa)
    assert 0.017 < kappa.std() < 0.023


def test_em_equals_approximate_newton_with_unit_step_on_the_nonlinear_system():
    plant = NonlinearSystem()
    sampler = ForwardSampling(plant, plant.observe, PerturbationPolicy(2, 2.0), 80, 50)
    w = torch.tensor([30.0, -6.0], dtype=f64)
    stats = sampler(w, generator=generator(2))
    assert stats.objective > 0
    em = directions.em(stats, w)
    newton = directions.approximate_newton(stats, floor=1e-14)
    torch.testing.assert_close(em.vector, newton.vector, rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize(
    "overrides",
    [
        ["experiment=nonlinear_small", "optimiser=em", "step=fixed"],
        [
            "experiment=nonlinear_small",
            "optimiser=approximate_newton",
            "step=linear_anneal",
            "step.alpha=12",
        ],
        ["experiment=arm_small", "optimiser=approximate_newton", "step.method=wolfe"],
        ["experiment=arm_small", "optimiser=em", "step=fixed"],
    ],
    ids=["nonlinear-em", "nonlinear-newton", "arm-wolfe", "arm-em"],
)
def test_short_runs_of_the_control_experiments(tmp_path, overrides):
    summary = train(
        config(
            *overrides,
            "iterations=3",
            "env.final_trajectories=50" if "nonlinear" in overrides[0] else "env.horizon=30",
        ),
        tmp_path,
    )
    assert summary["iterations"] == 3 and math.isfinite(summary["objective"])
