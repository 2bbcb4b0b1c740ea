"""Any registered Gymnasium environment, N copies side by side, in torch terms (issue 10).

`GymnasiumVector(env_id, num_envs, vectorization, max_steps=None)` runs `gymnasium.make_vec`
(sync: the sub-environments one after another in this process; async: one process each), its
episodes truncated by the environment's own time limit, or after max_steps steps if given.
`reset(seeds)` -> observations (N, *obs_shape) float64, each sub-environment reset with its own
seed; `step(actions)` -> (observations, rewards (N,) float64, ended (N,) bool), ended being
terminated or truncated. After its end a sub-environment resets itself at the next step
(Gymnasium's next-step autoreset); pgn.estimators.episodes masks those steps out.

Observations must be a Box (any shape); actions Discrete (long tensors) or a 1-D Box (float
vectors, clipped to the space's bounds before they are sent). `state()` and `restore(state)`
write the sub-environments as plain values (pgn.envs.simulator_state), for episodes that go on
across a checkpoint; `unsaveable()` says why they cannot be.
"""

from __future__ import annotations

import numpy as np
import torch

from pgn.envs import simulator_state

VECTORIZATIONS = ("sync", "async")


def time_limit(env_id: str) -> int | None:
    """The steps after which env_id's own TimeLimit truncates an episode (its registration's
    max_episode_steps), or None if it has none."""
    import gymnasium

    return gymnasium.spec(env_id).max_episode_steps


class GymnasiumVector:
    def __init__(
        self, env_id: str, num_envs: int, vectorization: str, max_steps: int | None = None
    ):
        import gymnasium
        from gymnasium import spaces

        if vectorization not in VECTORIZATIONS:
            raise ValueError(
                f"GymnasiumVector: vectorization must be one of {VECTORIZATIONS}, "
                f"got {vectorization!r}"
            )
        if num_envs < 2:
            raise ValueError(f"GymnasiumVector: need num_envs >= 2, got {num_envs}")
        limit = {} if max_steps is None else {"max_episode_steps": int(max_steps)}
        try:
            self.env = gymnasium.make_vec(
                env_id, num_envs=num_envs, vectorization_mode=vectorization, **limit
            )
        except gymnasium.error.Error as error:
            raise ValueError(f"env.id={env_id!r}: {error}") from None
        actions, observations = self.env.single_action_space, self.env.single_observation_space
        if not isinstance(observations, spaces.Box):
            raise ValueError(
                f"env.id={env_id!r}: observations are {observations}; pgn's policies need a Box"
            )
        if isinstance(actions, spaces.Discrete):
            self.discrete, self.n_actions = True, int(actions.n)
        elif isinstance(actions, spaces.Box) and len(actions.shape) == 1:
            self.discrete, self.n_actions = False, int(actions.shape[0])
            self._low, self._high = actions.low, actions.high
        else:
            raise ValueError(
                f"env.id={env_id!r}: actions are {actions}; pgn's heads need Discrete (a "
                "categorical head) or a 1-D Box (a Gaussian head)"
            )
        self.env_id, self.num_envs = env_id, num_envs
        self.obs_shape = tuple(observations.shape)
        self.time_limit = max_steps if max_steps is not None else time_limit(env_id)

    def reset(self, seeds: list[int]) -> torch.Tensor:
        observation, _ = self.env.reset(seed=[int(s) for s in seeds])
        return torch.as_tensor(np.asarray(observation, dtype=np.float64))

    def step(self, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        observation, reward, terminated, truncated = self.transition(actions)
        return observation, reward, terminated | truncated

    def transition(self, actions: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """(observations, rewards, terminated, truncated), the last two (N,) bool apart: a
        truncated step's observation is the state the time limit cut the episode at (a value
        function bootstraps from it), a terminated one's is terminal. The step after either is
        the sub-environment's reset (reward 0, its action ignored). `scores` keeps the rewards,
        the environment's own (as pgn.envs.normalization.Normalised's are)."""
        sent = actions.numpy()
        if not self.discrete:
            sent = np.clip(sent, self._low, self._high).astype(self._low.dtype)
        observation, reward, terminated, truncated, _ = self.env.step(sent)
        self.scores = torch.as_tensor(np.asarray(reward, dtype=np.float64))
        return (
            torch.as_tensor(np.asarray(observation, dtype=np.float64)),
            self.scores,
            torch.as_tensor(np.asarray(terminated)),
            torch.as_tensor(np.asarray(truncated)),
        )

    def unsaveable(self) -> str | None:
        """Why `state` cannot describe these sub-environments, or None."""
        if not hasattr(self.env, "envs"):
            return "its sub-environments run in their own processes (vectorization=async)"
        return simulator_state.unsupported(self.env.envs[0])

    def state(self) -> dict:
        """Each sub-environment's state, and which reset at their next step: {"envs": [dict]
        (N), "resetting": (N,) bool}."""
        return {
            "envs": [simulator_state.save(env) for env in self.env.envs],
            "resetting": torch.from_numpy(self.env._autoreset_envs.copy()),
        }

    def restore(self, state: dict) -> None:
        """Put back what `state` gave, into sub-environments made by the same id and N."""
        if len(state["envs"]) != self.num_envs:
            raise ValueError(
                f"restore: {len(state['envs'])} saved sub-environments, {self.num_envs} here"
            )
        for env, saved in zip(self.env.envs, state["envs"], strict=True):
            simulator_state.restore(env, saved)
        self.env._autoreset_envs = state["resetting"].numpy().copy()

    def close(self) -> None:
        self.env.close()
