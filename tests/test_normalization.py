"""VecNormalize's running normalisation (pgn.envs.normalization, env.norm_obs / env.norm_reward):
its moments against SB3's RunningMeanStd and numpy, what it takes in, frozen in evaluation,
and carried bit for bit through a checkpoint."""

import json

import numpy as np
import pytest
import torch

from pgn.envs.gymnasium_env import GymnasiumVector
from pgn.envs.normalization import Normalised, RunningMoments
from pgn.trainer.checkpoint import load_checkpoint
from pgn.trainer.loop import train
from pgn.trainer.saved import evaluate
from tests.test_train import config

f64 = torch.float64
BATCHES = [torch.randn(n, 3, generator=torch.Generator().manual_seed(n), dtype=f64) * n
           for n in (5, 1, 17, 0, 8)]  # fmt: skip


def test_the_moments_are_the_mean_and_variance_of_everything_taken_in():
    moments = RunningMoments((3,))
    for batch in BATCHES:
        moments.update(batch)
    everything = torch.cat(BATCHES)
    torch.testing.assert_close(moments.mean, everything.mean(0), rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(moments.var, everything.var(0, unbiased=False), rtol=1e-4, atol=0)
    assert moments.count == pytest.approx(len(everything) + 1e-4, rel=1e-15)


def test_the_moments_equal_sb3s_running_mean_std():
    common = pytest.importorskip("stable_baselines3.common.running_mean_std")
    theirs, ours = common.RunningMeanStd(shape=(3,)), RunningMoments((3,))
    for batch in [b for b in BATCHES if len(b)]:  # theirs takes no empty batch
        theirs.update(batch.numpy())
        ours.update(batch)
    np.testing.assert_allclose(ours.mean.numpy(), theirs.mean, rtol=1e-13, atol=0)
    np.testing.assert_allclose(ours.var.numpy(), theirs.var, rtol=1e-13, atol=0)
    assert ours.count == pytest.approx(theirs.count, rel=1e-15)


def test_training_takes_in_what_the_policy_acts_on_and_evaluation_nothing():
    """A reset's observations and each step's, but not an ended episode's last (its reset comes
    at the next step); a vector that is not training reads the moments and leaves them."""
    moments = RunningMoments((4,))
    vector = Normalised(GymnasiumVector("CartPole-v1", 2, "sync"), moments, None, True)
    observation = vector.reset([0, 1])
    assert moments.count == pytest.approx(2 + 1e-4)
    taken, pushes = 2, torch.ones(2, dtype=torch.long)
    for _ in range(60):
        observation, _, terminated, truncated = vector.transition(pushes)
        taken += int((~(terminated | truncated)).sum())
        assert observation.abs().max() <= 10
    assert moments.count == pytest.approx(taken + 1e-4) and taken < 2 + 2 * 60  # some ended
    before = moments.state()
    frozen = Normalised(GymnasiumVector("CartPole-v1", 2, "sync"), moments, None, False)
    raw = frozen.vector.reset([5, 6])
    read = frozen.reset([5, 6])
    torch.testing.assert_close(read, (raw - before["mean"]) / (before["var"] + 1e-8).sqrt())
    frozen.transition(pushes)
    assert moments.count == before["count"] and torch.equal(moments.mean, before["mean"])
    vector.close(), frozen.close()


def test_normalised_rewards_train_while_returns_are_reported_in_the_environments_own():
    """norm_reward divides each reward by the discounted return's spread; the batch's returns
    (what a run logs) are still sums of Pendulum's own rewards."""
    from pgn.estimators.step_batches import collect
    from pgn.tasks.gymnasium import network_policy
    from pgn.trainer.config import PolicyConfig

    vector = Normalised(GymnasiumVector("Pendulum-v1", 2, "sync"), None, RunningMoments(), True)
    policy = network_policy(vector, PolicyConfig(hidden=[4]), 0)
    batch, _ = collect(vector, policy, policy.initial(), 3, 250)
    assert not torch.allclose(batch.rewards, batch.scores)
    ended = (batch.truncated & batch.valid).nonzero().tolist()
    sums = [batch.scores[n, : t + 1].sum().item() for n, t in ended]
    assert batch.returns().tolist() == pytest.approx(sums, rel=1e-14)
    vector.close()


STEPS = ["env=gymnasium", "env.id=Pendulum-v1", "env.n_steps=32", "env.num_envs=2",
         "policy.hidden=[8]", "env.critic_hidden=[8]", "env.final_episodes=2",
         "env.evaluation_episodes=2", "tensorboard=false"]  # fmt: skip


def rows(run_dir):
    lines = (run_dir / "history.jsonl").read_text().splitlines()
    return [{k: v for k, v in json.loads(x).items() if not k.startswith("time/")} for x in lines]


@pytest.mark.parametrize("episodes", ["restart", "continue"])
def test_the_moments_survive_a_resume_bit_for_bit(tmp_path, episodes):
    overrides = [*STEPS, f"env.episodes={episodes}", "env.norm_reward=true"]
    train(config(*overrides, "iterations=4"), tmp_path / "whole")
    train(config(*overrides, "iterations=2"), tmp_path / "cut")
    train(config(*overrides, "iterations=4", "resume=true"), tmp_path / "cut")
    assert rows(tmp_path / "whole") == rows(tmp_path / "cut")
    kept = load_checkpoint(tmp_path / "cut" / "checkpoint.pt")["task"]["normalisation"]
    assert set(kept) == {"observations", "rewards"} and kept["observations"]["count"] > 4 * 64


def test_evaluation_reads_the_checkpoints_moments_frozen(tmp_path):
    train(config(*STEPS, "iterations=3"), tmp_path)
    checkpoint = tmp_path / "checkpoint.pt"
    first = evaluate(tmp_path, episodes=4)
    assert evaluate(tmp_path, episodes=4) == first  # frozen: playing moved nothing
    state = torch.load(checkpoint, weights_only=True)
    state["task"]["normalisation"] = {}  # the same parameters, reading raw observations
    torch.save(state, checkpoint)
    assert evaluate(tmp_path, episodes=4)["objective"] != first["objective"]
