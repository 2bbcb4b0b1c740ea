"""env=gymnasium (issue 10): the episodic estimator against a plain loop over each episode's own
steps, the Gymnasium wrapper against a plain single environment, bitwise reproducibility (sync
and async), and the configurations it refuses."""

import json

import gymnasium
import numpy as np
import pytest
import torch
from torch.func import hessian

from pgn.envs.gymnasium_env import GymnasiumVector
from pgn.estimators.episodes import EpisodeSampling, play
from pgn.tasks.gymnasium import network_policy
from pgn.trainer.config import ConfigError, PolicyConfig
from pgn.trainer.loop import train
from tests.test_train import config

f64 = torch.float64


class Countdown:
    """N sub-environments; episode i lasts 2 + (seed_i mod 5) steps. Observation (t, i, 1);
    reward 1 + action (Discrete(2)) plus 0.1 t. After its end a sub-environment keeps stepping
    (as Gymnasium's autoreset does), with rewards that must not count."""

    discrete, n_actions, obs_shape = True, 2, (3,)

    def __init__(self, num_envs):
        self.num_envs = num_envs

    def reset(self, seeds):
        self.lengths = torch.tensor([2 + s % 5 for s in seeds])
        self.t = torch.zeros(self.num_envs, dtype=torch.long)
        return self._obs()

    def _obs(self):
        index = torch.arange(self.num_envs, dtype=f64)
        return torch.stack([self.t.to(f64), index, torch.ones(self.num_envs, dtype=f64)], 1)

    def step(self, actions):
        reward = 1.0 + actions.to(f64) + 0.1 * self.t.to(f64)
        self.t = self.t + 1
        return self._obs(), reward, self.t == self.lengths


def small_policy(seed=0, n_obs=3, discrete=True):
    vector = type("Spaces", (), {"discrete": discrete, "n_actions": 2, "obs_shape": (n_obs,)})
    return network_policy(vector, PolicyConfig(hidden=[5]), seed)


def reference(policy, w, episodes, gamma, baseline, offset):
    """objective, gradient, H2 and the Fisher by a plain loop over each episode's own steps."""
    lengths = episodes.mask.sum(1).tolist()
    N = len(lengths)
    to_go = []
    for n, length in enumerate(lengths):
        r = [gamma**t * (episodes.rewards[n, t].item() + offset) for t in range(length)]
        to_go.append([sum(r[t:]) for t in range(length)])
    if baseline == "mean":
        means = []
        for t in range(max(lengths)):
            running = [to_go[n][t] for n in range(N) if t < lengths[n]]
            means.append(sum(running) / len(running))
        to_go = [[g - means[t] for t, g in enumerate(gs)] for gs in to_go]
    objective = (
        sum(
            gamma**t * (episodes.rewards[n, t].item() + offset)
            for n in range(N)
            for t in range(lengths[n])
        )
        / N
    )

    def Q(v):
        total = torch.zeros((), dtype=f64)
        for n in range(N):
            for t in range(lengths[n]):
                total = total + to_go[n][t] * policy.log_prob(
                    v, episodes.obs[n, t], episodes.actions[n, t]
                )
        return total / N

    gradient = torch.func.grad(Q)(w)
    fisher = sum(
        gamma**t * policy.fisher(w, episodes.obs[n, t][None])[0] / N
        for n in range(N)
        for t in range(lengths[n])
    )
    return objective, gradient, hessian(Q)(w), fisher


@pytest.mark.parametrize(("baseline", "offset"), [("none", 0.0), ("mean", 0.0), ("none", -1.5)])
def test_the_episodic_estimator_equals_a_loop_over_each_episodes_own_steps(baseline, offset):
    """Episodes of 2 to 6 steps, padded to 6 with steps that pay: objective, gradient, H2 v and
    G v against the plain loop (reward-to-go from each step, the Fisher discounted by gamma^t),
    to 1e-10; the gradient's standard error is that of the per-episode sums."""
    env, policy = Countdown(6), small_policy()
    w = policy.initial()
    sampling = EpisodeSampling(env, policy, 10, gamma=0.9, baseline=baseline, offset=offset)
    stats = sampling(w, seed=3)
    episodes = play(env, policy, w, 3, 10)
    lengths = episodes.mask.sum(1)
    assert lengths.min() < lengths.max() == episodes.mask.shape[1]  # lengths differ
    assert (episodes.rewards[~episodes.mask] == 0).all()
    objective, gradient, h2, fisher = reference(policy, w, episodes, 0.9, baseline, offset)
    torch.testing.assert_close(stats.objective.item(), objective, rtol=1e-10, atol=0)
    torch.testing.assert_close(stats.gradient, gradient, rtol=1e-10, atol=1e-12)
    v = torch.randn(policy.n_params, generator=torch.Generator().manual_seed(1), dtype=f64)
    torch.testing.assert_close(stats.h2_product(v), h2 @ v, rtol=1e-9, atol=1e-12)
    torch.testing.assert_close(stats.fisher_product(v), fisher @ v, rtol=1e-9, atol=1e-12)
    assert stats.samples == int(lengths.sum())


def test_the_wrapper_replays_each_episode_on_a_plain_environment():
    """play() on CartPole-v1 through gymnasium.vector, against a plain gymnasium.make episode
    per sub-environment, reset with the seed the batch gave it and fed the same actions: the
    same observations and rewards, and the episode ends where the mask says."""
    vector = GymnasiumVector("CartPole-v1", 4, "sync")
    policy = small_policy(n_obs=4)
    w = policy.initial()
    episodes = play(vector, policy, w, seed=11, max_steps=200)
    resets = np.random.SeedSequence(11).spawn(2)[0].generate_state(4).tolist()
    for n in range(4):
        plain = gymnasium.make("CartPole-v1")
        observation, _ = plain.reset(seed=resets[n])
        length = int(episodes.mask[n].sum())
        for t in range(length):
            np.testing.assert_array_equal(episodes.obs[n, t].numpy(), observation)
            observation, reward, terminated, truncated, _ = plain.step(int(episodes.actions[n, t]))
            assert episodes.rewards[n, t] == reward
            assert (terminated or truncated) == (t == length - 1 and length < 200)
    vector.close()


def history(run_dir):
    rows = [json.loads(line) for line in (run_dir / "history.jsonl").read_text().splitlines()]
    return [{k: v for k, v in r.items() if not k.startswith("time/")} for r in rows]


# the episodic estimator (env=gymnasium's preset is the step estimator: tests/test_step_batches.py)
NETWORK = ["env=gymnasium", "env.rollout=episodes", "env.critic=none", "env.num_envs=4",
           "env.max_steps=60", "policy.hidden=[8]",
           "env.evaluation_episodes=4", "env.final_episodes=4", "optimiser=approximate_newton_cg",
           "iterations=3", "tensorboard=false"]  # fmt: skip
GYM = [*NETWORK, "step=fixed", "step.alpha=0.1"]


def test_a_gymnasium_run_is_bitwise_reproducible_sync_and_async(tmp_path):
    train(config(*GYM), tmp_path / "a")
    train(config(*GYM), tmp_path / "b")
    train(config(*GYM, "env.vectorization=async"), tmp_path / "async")
    assert history(tmp_path / "a") == history(tmp_path / "b") == history(tmp_path / "async")
    assert history(tmp_path / "a")[1]["params"] != history(tmp_path / "a")[0]["params"]


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("env.id=NoSuchEnv-v0", "env.id='NoSuchEnv-v0'"),
        (
            "optimiser=approximate_newton",
            "it reads Statistics.h2, which env=gymnasium does not provide as matrices",
        ),
        ("step=line_search", "the Gymnasium objective is sampled"),
        ("env.baseline=median", "env.baseline='median' is invalid: none or mean"),
        ("env.evaluation_episodes=6", "env.evaluation_episodes=6 .*multiple of env.num_envs=4"),
    ],
)
def test_gymnasium_configurations_it_cannot_run_are_named(tmp_path, override, message):
    with pytest.raises(ConfigError, match=message):
        train(config(*NETWORK, "step=fixed", override), tmp_path)


def test_a_network_is_refused_for_an_environment_with_its_own_policy(tmp_path):
    with pytest.raises(ConfigError, match="env=arm has its own policy"):
        train(config("experiment=arm_small", "policy.hidden=[8]"), tmp_path)


def test_the_readmes_own_network_example_runs():
    """examples/own_network.py, the README's "Use it on your own problem", on a short budget."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "examples" / "own_network.py"
    spec = importlib.util.spec_from_file_location("own_network", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    history = example.main(["--iterations", "2", "--episodes", "4", "--max-steps", "50"])
    assert len(history) == 2 and all(np.isfinite(history))


def test_a_runs_vector_environment_is_closed_however_the_run_ends(tmp_path, monkeypatch):
    closed = []
    monkeypatch.setattr(GymnasiumVector, "close", lambda self: closed.append(self))
    train(config(*GYM), tmp_path / "ends")
    assert len(closed) == 1

    def fails(self, params, seed):
        raise RuntimeError("estimate failed")

    monkeypatch.setattr(EpisodeSampling, "__call__", fails)
    with pytest.raises(RuntimeError, match="estimate failed"):
        train(config(*GYM), tmp_path / "fails")
    assert len(closed) == 2


def test_orthogonal_initialisation_has_its_gains_and_its_seed():
    from pgn.policies.mlp import mlp

    net = mlp([4, 8, 8, 2], "tanh", 5, "orthogonal", head_gain=0.01)
    first, second, head = net[0].weight, net[2].weight, net[4].weight
    eye = lambda n: torch.eye(n, dtype=torch.float64)  # noqa: E731
    assert torch.allclose(first.T @ first, 2 * eye(4), atol=1e-12)  # gain sqrt(2)
    assert torch.allclose(second @ second.T, 2 * eye(8), atol=1e-12)
    assert torch.allclose(head @ head.T, 1e-4 * eye(2), atol=1e-14)  # the policy head's 0.01
    assert all((layer.bias == 0).all() for layer in (net[0], net[2], net[4]))
    again = mlp([4, 8, 8, 2], "tanh", 5, "orthogonal", head_gain=0.01)
    assert all(torch.equal(a, b) for a, b in zip(net.parameters(), again.parameters(), strict=True))


def test_a_bad_initialisation_is_named(tmp_path):
    with pytest.raises(ConfigError, match="policy.init='xavier' is invalid"):
        train(config(*GYM, "policy.init=xavier"), tmp_path)


def test_episodes_last_the_environments_own_time_limit_unless_max_steps_is_given(tmp_path):
    """env.max_steps=None keeps Pendulum-v1's 200 steps; max_steps=50 truncates episodes at 50
    (every truncated step is an episode's 50th); an environment without a time limit of its
    own needs the key."""
    from pgn.estimators.step_batches import collect

    own = GymnasiumVector("Pendulum-v1", 2, "sync")
    cut = GymnasiumVector("Pendulum-v1", 2, "sync", max_steps=50)
    assert (own.time_limit, cut.time_limit) == (200, 50)
    policy = network_policy(cut, PolicyConfig(hidden=[4]), 0)
    for vector in (own, cut):
        batch, _ = collect(vector, policy, policy.initial(), 3, 230)
        ages = batch.age[batch.truncated]
        assert len(ages) >= 2 and (ages == vector.time_limit - 1).all()
        vector.close()
    gymnasium.register("UnlimitedPendulum-v0", "gymnasium.envs.classic_control:PendulumEnv")
    with pytest.raises(ConfigError, match="env.max_steps=None is invalid: env.id='Unlimited"):
        train(config("env=gymnasium", "env.id=UnlimitedPendulum-v0"), tmp_path)
