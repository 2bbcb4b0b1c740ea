"""Episodes carried across batches (env.episodes=continue): the simulators' state written as
plain values and put back bit for bit, an episode spanning a batch boundary returning its hand-
summed rewards, a resumed run mid-episode equal to an uninterrupted one, evaluation that leaves
the running episodes alone, and clear errors where the state cannot be saved."""

import io

import gymnasium
import numpy as np
import pytest
import torch

from pgn.envs import simulator_state
from pgn.envs.gymnasium_env import GymnasiumVector
from pgn.estimators.episode_stream import EpisodeStream
from pgn.estimators.step_batches import collect
from pgn.tasks.task import TaskContext, build_task
from pgn.trainer.config import ConfigError
from pgn.trainer.loop import train
from tests.test_gymnasium import small_policy
from tests.test_step_batches import STEPS, rows
from tests.test_train import config

# classic control and MuJoCo; Ant and Reacher read positions MjData derives before they step
IDS = ["CartPole-v1", "Acrobot-v1", "Pendulum-v1", "MountainCarContinuous-v0",
       "InvertedPendulum-v5", "Hopper-v5", "Ant-v5", "Reacher-v5"]  # fmt: skip


def through_a_checkpoint(state):
    buffer = io.BytesIO()
    torch.save(state, buffer)
    buffer.seek(0)
    return torch.load(buffer, weights_only=True)


@pytest.mark.parametrize("env_id", IDS)
def test_a_restored_simulator_steps_on_bit_for_bit(env_id):
    """Save one environment after 57 steps, restore it into a fresh one, then step both with the
    same actions through their own resets: equal observations, rewards and ends."""
    played = gymnasium.make(env_id)
    played.reset(seed=3)
    played.action_space.seed(0)
    actions = [played.action_space.sample() for _ in range(300)]
    for action in actions[:57]:
        if any(played.step(action)[2:4]):
            played.reset()
    restored = gymnasium.make(env_id)
    simulator_state.restore(restored, through_a_checkpoint(simulator_state.save(played)))
    ends = 0
    for action in actions[57:]:
        a, b = played.step(action), restored.step(action)
        assert np.array_equal(a[0], b[0]) and a[1:4] == b[1:4]
        if any(a[2:4]):
            ends += 1
            assert np.array_equal(played.reset()[0], restored.reset()[0])
    assert ends >= 1 or env_id in ("Acrobot-v1", "MountainCarContinuous-v0", "Ant-v5")


def test_a_fresh_simulator_is_not_the_restored_one():
    """The check above can fail: without the restore, the same actions give other observations."""
    played, fresh = gymnasium.make("Pendulum-v1"), gymnasium.make("Pendulum-v1")
    played.reset(seed=3)
    fresh.reset(seed=4)
    action = np.zeros(1, dtype=np.float32)
    assert not np.array_equal(played.step(action)[0], fresh.step(action)[0])


class Opaque(gymnasium.Env):
    """An environment of unknown make: pgn cannot know its hidden state."""

    observation_space = gymnasium.spaces.Box(-1.0, 1.0, (2,))
    action_space = gymnasium.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(2, dtype=np.float32), {}

    def step(self, action):
        return np.zeros(2, dtype=np.float32), 0.0, False, False, {}


def test_an_environment_of_unknown_family_is_refused_by_name(tmp_path):
    gymnasium.register("OpaqueForPgn-v0", entry_point=Opaque, max_episode_steps=20)
    vector = GymnasiumVector("OpaqueForPgn-v0", 2, "sync")
    with pytest.raises(ValueError, match=r"env.id='OpaqueForPgn-v0' cannot give it: .*Opaque"):
        EpisodeStream(vector, "continue")
    assert EpisodeStream(vector, "restart").state() is None
    vector.close()
    with pytest.raises(ConfigError, match="env.episodes='continue' needs the simulators"):
        train(config(*STEPS, "env.id=OpaqueForPgn-v0", "env.episodes=continue"), tmp_path)


def test_continue_needs_sync_and_the_step_estimator(tmp_path):
    with pytest.raises(ConfigError, match="env.episodes='continue' is invalid: continue needs"):
        train(config(*STEPS, "env.episodes=continue", "env.vectorization=async"), tmp_path / "a")
    with pytest.raises(ConfigError, match="env.episodes='restart' is invalid: rollout=steps"):
        train(config(*STEPS, "env.rollout=episodes", "env.episodes=restart"), tmp_path / "b")


def test_an_episode_spanning_batches_returns_its_hand_summed_rewards():
    """Pendulum's episodes are 200 steps: batches of 150, 100 and 200 steps from one reset end
    the first episodes at step 49 of the second batch and the next (begun at its step 51, after
    the reset step) at step 150 of the third, each with the return of its own 200 rewards;
    restarted, the second batch ends no episode."""
    env = GymnasiumVector("Pendulum-v1", 2, "sync")
    policy = small_policy(0, n_obs=3, discrete=False)
    w = policy.initial()
    first, carry = collect(env, policy, w, 1, 150)
    second, carry = collect(env, policy, w, 2, 100, carry)
    third, _ = collect(env, policy, w, 3, 200, carry)
    assert (second.age[:, 0] == 150).all() and second.truncated[:, 49].all()
    by_hand = first.rewards.sum(1) + second.rewards[:, :50].sum(1)
    assert torch.allclose(second.returns(), by_hand, atol=1e-9, rtol=0)
    assert third.truncated[:, 150].all() and second.valid[:, 51:].all()
    by_hand = second.rewards[:, 51:].sum(1) + third.rewards[:, :151].sum(1)
    assert torch.allclose(third.returns(), by_hand, atol=1e-9, rtol=0)
    assert len(collect(env, policy, w, 2, 100)[0].returns()) == 0
    env.close()


CONTINUE = [*STEPS, "env.episodes=continue", "env.max_steps=500"]


def test_a_run_resumed_mid_episode_is_bitwise_the_uninterrupted_one(tmp_path):
    train(config(*CONTINUE, "iterations=4"), tmp_path / "whole")
    train(config(*CONTINUE, "iterations=2"), tmp_path / "cut")
    saved = torch.load(tmp_path / "cut" / "checkpoint.pt", weights_only=True)
    carry = saved["task"]["episodes"]["carry"]
    assert (carry["valid"] & (carry["age"] > 0)).any()  # the cut falls inside an episode
    train(config(*CONTINUE, "iterations=4", "resume=true"), tmp_path / "cut")
    assert rows(tmp_path / "whole") == rows(tmp_path / "cut")
    train(config(*STEPS, "env.episodes=restart", "iterations=4"), tmp_path / "restarted")
    assert rows(tmp_path / "restarted")[1:] != rows(tmp_path / "whole")[1:]


def test_evaluation_leaves_the_running_episodes_alone(tmp_path):
    """With continue the estimator plays on sub-environments of its own: `final` between two
    estimates changes neither the carried state nor the next estimate."""
    cfg = config(*CONTINUE)
    task = build_task(cfg.env, TaskContext(1, 2, policy=cfg.policy))
    w = task.initial
    task.estimate(w, 5)
    before = task.state()["episodes"]
    task.final(w, 9)
    after = task.state()["episodes"]
    assert all(torch.equal(before["carry"][k], after["carry"][k]) for k in before["carry"])
    task.close()
