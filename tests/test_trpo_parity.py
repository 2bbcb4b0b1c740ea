"""pgn's natural gradient with its trust region equals sb3-contrib's TRPO on the same batch, stage
by stage (pgn.experiments.trpo_parity), and the comparison fails when one stage of pgn's is
swapped for its neighbour."""

import pytest
import torch

pytest.importorskip("sb3_contrib", reason="sb3-contrib's TRPO is in the dev and compare extras")

from pgn.estimators import advantages, step_batches  # noqa: E402
from pgn.experiments import trpo_parity, trpo_recorded  # noqa: E402
from pgn.experiments.trpo_parity import compare  # noqa: E402
from pgn.experiments.trpo_recorded import trpo_arguments  # noqa: E402
from pgn.trainer.cli import compose  # noqa: E402

# 2 x 256 steps: Pendulum-v1's episodes (200 steps) are truncated inside a batch, CartPole-v1's
# terminate, Hopper-v5's Gaussian has 3 action dimensions
SMALL = ["env.num_envs=2", "env.n_steps=256"]


def failed(rows: list[dict]) -> set[str]:
    return {row["stage"] for row in rows if row["ok"] is False}


@pytest.mark.parametrize("env_id", ["Pendulum-v1", "CartPole-v1", "Hopper-v5"])
def test_every_stage_equals_trpos_on_the_same_batch(env_id):
    rows = compare(env_id, SMALL, iterations=2, seed=0)
    assert failed(rows) == set()
    assert {row["stage"] for row in rows} >= {label for _, label in trpo_parity.STAGES}
    truncations = [r for r in rows if r["stage"] == "bootstrap at truncation"]
    assert all(r["size"] > 0 for r in truncations) == (env_id == "Pendulum-v1")


def test_the_stages_hold_at_later_iterations_and_other_settings():
    """Three batches (TRPO's policy stepping, pgn's critic carrying its own Adam state), with
    other values of the mapped keys."""
    other = [*SMALL, "env.gamma=0.95", "env.gae_lambda=0.9", "optimiser.cg_iterations=5",
             "optimiser.cg_damping=0.3", "step.damping=0.3", "step.max_kl=0.05",
             "env.critic_minibatch=64", "env.critic_epochs=3"]  # fmt: skip
    rows = compare("Pendulum-v1", other, iterations=3, seed=1)
    assert failed(rows) == set() and max(r["iteration"] for r in rows) == 3


def test_trpos_arguments_follow_pgns_keys():
    cfg = compose(*trpo_parity.BASE, "env.n_steps=128", "step.max_backtracks=4")
    arguments = trpo_arguments(cfg)
    assert arguments["n_steps"] == 128 and arguments["line_search_max_iter"] == 5
    assert arguments["target_kl"] == cfg.step.max_kl and arguments["cg_damping"] == 0.1


def test_unnormalised_advantages_fail_from_the_gradient_on(monkeypatch):
    monkeypatch.delitem(trpo_recorded.TRPO_KEYS, "env.normalize_advantage")  # TRPO keeps its own
    rows = compare("Pendulum-v1", [*SMALL, "env.normalize_advantage=false"], 1, 0)
    stages = {"advantages, normalised", "policy gradient", "CG direction (TRPO's x_0)"}
    assert stages <= failed(rows)


def test_a_step_sized_without_the_damping_fails_the_scale():
    rows = compare("Pendulum-v1", [*SMALL, "step.damping=0"], 1, 0)
    assert "step scale" in failed(rows)
    assert "CG direction (TRPO's x_0)" not in failed(rows)


def test_a_bootstrap_at_termination_fails_the_advantages(monkeypatch):
    def bootstrapped(rewards, values, following, terminated, truncated, valid, gamma, lam):
        return advantages.gae(rewards, values, following, torch.zeros_like(terminated),
                              terminated | truncated, valid, gamma, lam)  # fmt: skip

    monkeypatch.setattr(step_batches, "gae", bootstrapped)
    rows = compare("CartPole-v1", SMALL, 1, 0)
    assert {"GAE advantages", "policy gradient"} <= failed(rows)


def test_relative_damping_and_the_summed_kl_fail_the_fisher_product():
    relative = compare("Pendulum-v1", [*SMALL, "optimiser.cg_damping_scale=relative"], 1, 0)
    assert "CG direction (TRPO's x_0)" in failed(relative)
    summed = compare("Hopper-v5", [*SMALL, "env.action_kl=sum"], 1, 0)
    assert "Fisher-vector product (damped), random v" in failed(summed)
