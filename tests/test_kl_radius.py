"""step=kl_radius (pgn/steps/kl_radius.py): the step moves the policy by max_kl of the KL it is
told (step.kl=states: the mean per-state KL; fisher: the estimator's, for episodes the
discounted sum over each episode's states averaged over episodes), whatever the direction's
length; the trainer hands it that KL's product of the iteration's estimate, and a checkpoint
written before step.kl existed resumes as what it was (fisher)."""

import pytest
import torch

from pgn.core.statistics import Direction
from pgn.directions import approximate_newton_cg, steepest
from pgn.estimators.episodes import EpisodeSampling, play
from pgn.steps import KLRadius
from pgn.trainer.config import ConfigError
from pgn.trainer.loop import train
from tests.test_gymnasium import NETWORK, Countdown, history, small_policy
from tests.test_train import config

f64 = torch.float64


def discounted_kl(policy, old, new, episodes, gamma, per_state=False):
    """mean over episodes of sum_t gamma^t KL(pi_old(.|s_t) || pi_new(.|s_t)), by a plain loop
    over each episode's own steps and both actions; per_state: the mean over every state of
    KL(pi_old(.|s) || pi_new(.|s)) instead."""
    total = 0.0
    N = episodes.mask.shape[0]
    for n in range(N):
        for t in range(int(episodes.mask[n].sum())):
            s = episodes.obs[n, t]
            for a in (torch.tensor(0), torch.tensor(1)):
                log_old, log_new = policy.log_prob(old, s, a), policy.log_prob(new, s, a)
                weight = 1.0 if per_state else gamma**t
                total += weight * (log_old.exp() * (log_old - log_new)).item()
    return total / (int(episodes.mask.sum()) if per_state else N)


@pytest.mark.parametrize("direction", [steepest, approximate_newton_cg], ids=lambda f: f.__name__)
def test_the_step_moves_the_policy_by_max_kl(direction):
    """On Countdown's episodes: the realised discounted KL of the step, against max_kl = 1e-4,
    to 1% (the KL's third-order term at this radius is smaller)."""
    env, policy = Countdown(6), small_policy()
    w = policy.initial()
    sampling = EpisodeSampling(env, policy, 10, gamma=0.9)
    stats = sampling(w, seed=3)
    p = direction(stats) if direction is steepest else direction(stats, 1e-10, None)
    step = KLRadius(1e-4, kl="fisher")(w, p, None, iteration=1, metric=stats.fisher_product)
    episodes = play(env, policy, w, 3, 10)
    realised = discounted_kl(policy, w, w + step.size * p.vector, episodes, 0.9)
    assert realised == pytest.approx(1e-4, rel=1e-2)


@pytest.mark.parametrize("direction", [steepest, approximate_newton_cg], ids=lambda f: f.__name__)
def test_the_step_moves_the_mean_per_state_kl_by_max_kl(direction):
    """The same episodes under step.kl=states: the realised mean per-state KL is max_kl, to 1%
    (the discounted sum over episodes of 2-6 steps is another number: the metric matters)."""
    env, policy = Countdown(6), small_policy()
    w = policy.initial()
    stats = EpisodeSampling(env, policy, 10, gamma=0.9)(w, seed=3)
    p = direction(stats) if direction is steepest else direction(stats, 1e-10, None)
    rule = KLRadius(1e-4)
    assert rule.metric == "kl"
    step = rule(w, p, None, iteration=1, metric=stats.operator(rule.metric, "test"))
    episodes, new = play(env, policy, w, 3, 10), w + step.size * p.vector
    assert discounted_kl(policy, w, new, episodes, 0.9, per_state=True) == pytest.approx(
        1e-4, rel=1e-2
    )
    assert not discounted_kl(policy, w, new, episodes, 0.9) == pytest.approx(1e-4, rel=0.1)


def test_the_step_does_not_depend_on_the_directions_length():
    g = torch.Generator().manual_seed(0)
    a = torch.randn(5, 5, generator=g, dtype=f64)
    metric = lambda v: a @ a.T @ v  # noqa: E731
    p = torch.randn(5, generator=g, dtype=f64)
    rule = KLRadius(0.05)
    step = rule(None, Direction(p, 1.0, "x"), None, iteration=1, metric=metric)
    scaled = rule(None, Direction(7.5 * p, 1.0, "x"), None, iteration=1, metric=metric)
    torch.testing.assert_close(step.size * p, scaled.size * 7.5 * p, rtol=1e-14, atol=0)
    assert 0.5 * step.size**2 * (p @ metric(p)).item() == pytest.approx(0.05, rel=1e-12)


def test_a_direction_the_metric_cannot_measure_takes_no_step():
    rule = KLRadius(0.01)
    step = rule(None, Direction(torch.ones(3, dtype=f64), 1.0, "x"), None, iteration=1,
                metric=lambda v: 0 * v)  # fmt: skip
    assert (step.size, step.reason) == (0.0, "flat_metric")
    with pytest.raises(ValueError, match="needs the estimate's kl product"):
        rule(None, Direction(torch.ones(3, dtype=f64), 1.0, "x"), None, iteration=1)
    with pytest.raises(ValueError, match="max_kl must be > 0, got 0"):
        KLRadius(0.0)
    with pytest.raises(ValueError, match="kl must be one of \\['fisher', 'states'\\], got 'mean'"):
        KLRadius(0.01, kl="mean")


def test_a_gymnasium_run_takes_kl_radius_steps(tmp_path):
    """The trainer passes each lane the KL product of its own estimate: every step is logged
    with its curvature p^T K p, and alpha^2 p^T K p / 2 = max_kl."""
    cfg = config(*NETWORK, "step=kl_radius", "step.max_kl=0.02", "optimiser.cg_damping=0.1")
    train(cfg, tmp_path)
    rows = history(tmp_path)[1:]
    assert len(rows) == 3
    for row in rows:
        kl = 0.5 * row["step/size"] ** 2 * row["step/kl_curvature"]
        assert kl == pytest.approx(0.02, rel=1e-12)
        assert row["direction/damping_lambda"] > 0


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("step.max_kl=0", "KLRadius: max_kl must be > 0, got 0.0"),
        ("optimiser.cg_damping=-1", "optimiser.cg_damping=-1"),
    ],
)
def test_bad_radii_and_dampings_are_named(tmp_path, override, message):
    with pytest.raises(ConfigError, match=message):
        train(config(*NETWORK, "step=kl_radius", override), tmp_path)


@pytest.mark.parametrize(("kl", "realised"), [("states", True), ("fisher", False)])
def test_the_trainer_hands_the_step_the_kl_it_is_told(tmp_path, kl, realised):
    """step=trust_region logs the exact mean per-state KL at its first trial alpha_0 (no
    backtracking allowed): with step.kl=states it is max_kl to second order, with step.kl=fisher
    (the discounted sum over episodes of up to 60 steps, a larger number) far from it."""
    cfg = config(*NETWORK, "step=trust_region", "step.max_kl=0.001", f"step.kl={kl}",
                 "step.max_backtracks=0", "step.damping=0")  # fmt: skip
    train(cfg, tmp_path)
    first = history(tmp_path)[1]
    assert (first["step/kl"] == pytest.approx(0.001, rel=0.05)) is realised


def test_a_checkpoint_from_before_step_kl_resumes_as_fisher(tmp_path):
    """A run whose saved config and checkpoint lack step.kl was sized by the estimator's Fisher:
    `pgn resume` fills in kl=fisher and continues, and resuming it under the new default
    (states) is refused with the key named."""
    import json

    from pgn.trainer import cli

    cfg = config(*NETWORK, "step=kl_radius", "step.kl=fisher", "iterations=2")
    train(cfg, tmp_path)
    saved = (tmp_path / "config.yaml").read_text()
    (tmp_path / "config.yaml").write_text(saved.replace("  kl: fisher\n", ""))
    checkpoint = tmp_path / "checkpoint.pt"  # the identity it records, without the key
    state = torch.load(checkpoint, weights_only=True)
    identity = json.loads(state["identity"])
    identity["step"].pop("kl")
    state["identity"] = json.dumps(identity, sort_keys=True)
    torch.save(state, checkpoint)
    with pytest.raises(ConfigError, match="step.kl \\(checkpoint 'fisher', now 'states'\\)"):
        train(config(*NETWORK, "step=kl_radius", "iterations=3", "resume=true"), tmp_path)
    assert cli.main(["resume", str(tmp_path), "iterations=3"]) == 0
    assert len(history(tmp_path)) == 4
