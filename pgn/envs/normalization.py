"""Running normalisation of observations and rewards, as Stable-Baselines3's VecNormalize does it
(env.norm_obs, env.norm_reward).

RunningMoments holds the mean and variance of every value it has taken in, merged batch by
batch by the parallel update (Chan, Golub & LeVeque 1979), from mean 0, variance 1 and a count of
1e-4 (SB3's RunningMeanStd):
    delta = m_B - m,  n' = n + n_B,  m' = m + delta n_B / n',
    v' = (v n + v_B n_B + delta^2 n n_B / n') / n'
Normalised(vector, observations, rewards, training) wraps a pgn.envs.gymnasium_env.
GymnasiumVector and gives its observations as clip((o - m) / sqrt(v + 1e-8), -clip, clip) and,
with reward moments, its rewards as clip(r / sqrt(v_R + 1e-8), -clip, clip), v_R the variance of
the discounted return R <- gamma R + r (R reset at an episode's end). While `training`, the
moments first take in what the policy will act on: the observations a reset gives and each
step's, but not an ended episode's last (Gymnasium's next-step autoreset gives the reset one at
the step after), and each step's R. Evaluation wraps its own vector with the same moments and
training=False: frozen, and its rewards are the environment's own. `scores` are always the
environment's own rewards of the last transition, for the returns a run reports.
"""

from __future__ import annotations

import torch

EPSILON = 1e-8  # in the normalisations' square roots, as VecNormalize's


class RunningMoments:
    def __init__(self, shape: tuple[int, ...] = ()):
        self.mean = torch.zeros(shape, dtype=torch.float64)
        self.var = torch.ones(shape, dtype=torch.float64)
        self.count = 1e-4

    def update(self, batch: torch.Tensor) -> None:
        """Take in batch (B, *shape) (B may be 0)."""
        if len(batch) == 0:
            return
        mean, var, n = batch.mean(0), batch.var(0, unbiased=False), len(batch)
        delta, total = mean - self.mean, self.count + n
        self.mean = self.mean + delta * n / total
        self.var = (self.var * self.count + var * n + delta**2 * self.count * n / total) / total
        self.count = total

    def state(self) -> dict:
        return {"mean": self.mean.clone(), "var": self.var.clone(), "count": self.count}

    def restore(self, state: dict) -> None:
        self.mean, self.var = state["mean"].clone(), state["var"].clone()
        self.count = float(state["count"])


class Normalised:
    """A GymnasiumVector whose observations (and rewards) are normalised (module docstring)."""

    def __init__(
        self,
        vector,
        observations: RunningMoments | None,
        rewards: RunningMoments | None,
        training: bool,
        gamma: float = 0.99,
        clip_obs: float = 10.0,
        clip_reward: float = 10.0,
    ):
        if rewards is not None and not training:
            raise ValueError("Normalised: rewards are normalised only while training")
        self.vector, self.observations, self.rewards = vector, observations, rewards
        self.training, self.gamma = training, gamma
        self.clip_obs, self.clip_reward = clip_obs, clip_reward
        self.returns = torch.zeros(vector.num_envs, dtype=torch.float64)
        self.resetting = torch.zeros(vector.num_envs, dtype=torch.bool)  # their step resets
        self.scores = None

    def __getattr__(self, name):  # env_id, num_envs, obs_shape, discrete, n_actions, ...
        return getattr(self.vector, name)

    def _observe(self, observation: torch.Tensor, acted: torch.Tensor) -> torch.Tensor:
        if self.observations is None:
            return observation
        if self.training:
            self.observations.update(observation[acted])
        scale = (self.observations.var + EPSILON).sqrt()
        centred = (observation - self.observations.mean) / scale
        return centred.clamp(-self.clip_obs, self.clip_obs)

    def reset(self, seeds: list[int]) -> torch.Tensor:
        self.returns = torch.zeros(self.vector.num_envs, dtype=torch.float64)
        self.resetting = torch.zeros(self.vector.num_envs, dtype=torch.bool)
        observation = self.vector.reset(seeds)
        return self._observe(observation, torch.ones(len(observation), dtype=torch.bool))

    def transition(self, actions: torch.Tensor) -> tuple[torch.Tensor, ...]:
        observation, reward, terminated, truncated = self.vector.transition(actions)
        ended = terminated | truncated
        self.scores = reward
        if self.rewards is not None:  # a reset step is no transition: no reward, no return
            moved = ~self.resetting
            self.returns = torch.where(moved, self.returns * self.gamma + reward, 0.0)
            self.rewards.update(self.returns[moved])
            scale = (self.rewards.var + EPSILON).sqrt()
            reward = (reward / scale).clamp(-self.clip_reward, self.clip_reward)
            self.returns = torch.where(ended, 0.0, self.returns)
        self.resetting = ended
        return self._observe(observation, ~ended), reward, terminated, truncated

    def step(self, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        observation, reward, terminated, truncated = self.transition(actions)
        return observation, reward, terminated | truncated

    def state(self) -> dict:
        """The simulators' state (GymnasiumVector.state), each running discounted return and
        which sub-environments reset at their next step."""
        return {
            "vector": self.vector.state(),
            "returns": self.returns.clone(),
            "resetting": self.resetting.clone(),
        }

    def restore(self, state: dict) -> None:
        self.vector.restore(state["vector"])
        self.returns, self.resetting = state["returns"].clone(), state["resetting"].clone()

    def close(self) -> None:
        self.vector.close()
