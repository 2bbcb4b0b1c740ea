"""The sub-environments a step estimator draws its batches from (env.episodes).

    restart   every batch resets its N sub-environments first (seeds from the iteration's):
              an episode longer than n_steps is cut at the batch's end and its later states
              are never sampled
    continue  a batch goes on from where the last one stopped, as SB3's rollouts do: episodes
              span batches, the first batch alone resets; `state` holds the simulators (as
              plain values, pgn.envs.simulator_state) with the observations, validity, ages
              and reward sums of the running episodes (pgn.estimators.step_batches.Carry), so
              a resumed run steps on as an uninterrupted one, bit for bit

With `continue` the stream owns its sub-environments: evaluation must play on others, or it
would reset the running episodes.
"""

from __future__ import annotations

from dataclasses import asdict

import torch

from pgn.estimators.step_batches import Carry, StepBatch, collect
from pgn.policies.torch_policy import TorchPolicy

EPISODES = ("restart", "continue")


class EpisodeStream:
    def __init__(self, env, episodes: str):
        """env: a pgn.envs.gymnasium_env.GymnasiumVector; episodes: one of EPISODES."""
        if episodes not in EPISODES:
            raise ValueError(f"EpisodeStream: episodes must be one of {EPISODES}, got {episodes!r}")
        problem = env.unsaveable() if episodes == "continue" else None
        if problem:
            raise ValueError(
                f"env.episodes='continue' needs the simulators' state in the checkpoint, and "
                f"env.id={env.env_id!r} cannot give it: {problem}; use env.episodes=restart"
            )
        self.env, self.episodes, self.carry = env, episodes, None

    def batch(
        self, policy: TorchPolicy, params: torch.Tensor, seed: int, n_steps: int
    ) -> StepBatch:
        """n_steps steps of each sub-environment (step_batches.collect), from resets or from
        where the last batch stopped."""
        batch, carry = collect(self.env, policy, params, seed, n_steps, self.carry)
        if self.episodes == "continue":
            self.carry = carry
        return batch

    def state(self) -> dict | None:
        """None before the first batch or with `restart`; else the carry and the simulators."""
        if self.carry is None:
            return None
        return {"carry": asdict(self.carry), "simulators": self.env.state()}

    def restore(self, state: dict | None) -> None:
        """Go on from a state that `state` gave (None: from resets, at the next batch)."""
        if state is None:
            return
        self.env.restore(state["simulators"])
        self.carry = Carry(**state["carry"])
