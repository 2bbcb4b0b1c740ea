"""sb3-contrib's TRPO in float64, recorded stage by stage, and its batches in pgn's terms (for
pgn.experiments.trpo_parity).

TRPO is built from a pgn config (TRPO_KEYS maps each pgn key to TRPO's argument) with its policy
cast to double, a feature extractor that reads SB3's float32 observations as float64, a rollout
buffer and the vector's rewards in float64, so that its own code runs in pgn's precision. A
recording vector keeps each step's rewards before TRPO adds a truncation's bootstrap to them; a
recording conjugate-gradient solver keeps TRPO's right-hand side, its damped products, its
random start, its iterations and its result. Needs stable-baselines3 and sb3-contrib (the
compare and dev extras).
"""

from __future__ import annotations

import copy
from contextlib import contextmanager

import numpy as np
import torch
from omegaconf import OmegaConf

from pgn.estimators.step_batches import StepBatch

# pgn's key -> (TRPO's argument, its value from pgn's)
TRPO_KEYS = {
    "env.num_envs": ("n_envs", int),
    "env.n_steps": ("n_steps", int),
    "env.gamma": ("gamma", float),
    "env.gae_lambda": ("gae_lambda", float),
    "env.normalize_advantage": ("normalize_advantage", bool),
    "env.critic_lr": ("learning_rate", float),
    "env.critic_epochs": ("n_critic_updates", int),
    "env.critic_minibatch": ("batch_size", int),
    "optimiser.cg_iterations": ("cg_max_steps", int),
    "optimiser.cg_damping": ("cg_damping", float),
    "step.max_kl": ("target_kl", float),
    "step.shrink": ("line_search_shrinking_factor", float),
    "step.max_backtracks": ("line_search_max_iter", lambda n: int(n) + 1),  # trials
}
# sb3-contrib TRPO's own defaults of those arguments (its __init__'s; a test checks them)
TRPO_DEFAULTS = {
    "n_envs": 1,
    "n_steps": 2048,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "normalize_advantage": True,
    "learning_rate": 1e-3,
    "n_critic_updates": 10,
    "batch_size": 128,
    "cg_max_steps": 15,
    "cg_damping": 0.1,
    "target_kl": 0.01,
    "line_search_shrinking_factor": 0.8,
    "line_search_max_iter": 10,
}


def trpo_arguments(cfg) -> dict:
    """TRPO's keyword arguments (and n_envs) from pgn's config, by TRPO_KEYS."""
    return {name: cast(OmegaConf.select(cfg, key)) for key, (name, cast) in TRPO_KEYS.items()}


# the rollout buffer's arrays kept in float64 (SB3 keeps them in float32)
FLOAT64 = ("actions", "rewards", "returns", "episode_starts", "values", "log_probs", "advantages")


def _sb3():
    try:
        import sb3_contrib  # noqa: F401
        import stable_baselines3  # noqa: F401
    except ImportError:
        raise SystemExit(
            "trpo_parity: needs stable-baselines3 and sb3-contrib (pip install -e '.[compare]')"
        ) from None
    from gymnasium import spaces
    from stable_baselines3.common.buffers import RolloutBuffer
    from stable_baselines3.common.preprocessing import get_flattened_obs_dim
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class Float64Features(BaseFeaturesExtractor):
        """The policy's observations (already rounded to float32 by SB3) as float64."""

        def __init__(self, observation_space: spaces.Box):
            super().__init__(observation_space, get_flattened_obs_dim(observation_space))

        def forward(self, observations: torch.Tensor) -> torch.Tensor:
            return observations.flatten(1).double()

    class Float64Buffer(RolloutBuffer):
        """SB3's rollout buffer with float64 actions, rewards, values and advantages (its
        samples' actions too)."""

        def reset(self) -> None:
            super().reset()
            for key in FLOAT64:
                setattr(self, key, getattr(self, key).astype(np.float64))

        def _get_samples(self, batch_inds, env=None):
            """As SB3's, without its cast of the actions to float32."""
            samples = super()._get_samples(batch_inds, env)
            return samples._replace(actions=self.to_torch(self.actions[batch_inds]))

    class Recorder(VecEnvWrapper):
        """Each step's rewards, ends and infos as the vector returns them, before TRPO adds a
        truncation's bootstrap to the rewards in place."""

        def __init__(self, venv):
            super().__init__(venv)
            self.steps = []

        def reset(self):
            return self.venv.reset()

        def step_wait(self):
            obs, rewards, dones, infos = self.venv.step_wait()
            self.steps.append((obs.copy(), rewards.copy(), dones.copy(), copy.deepcopy(infos)))
            return obs, rewards, dones, infos

    return Float64Features, Float64Buffer, Recorder


def sb3_model(env_id: str, cfg, seed: int):
    """sb3-contrib's TRPO in float64 on env_id with pgn's config's values (trpo_arguments), and
    its recording vector."""
    from sb3_contrib import TRPO
    from stable_baselines3.common.env_util import make_vec_env

    features, buffer, recorder = _sb3()
    arguments = trpo_arguments(cfg)
    vector = make_vec_env(env_id, n_envs=arguments.pop("n_envs"), seed=seed)
    vector.buf_rews = vector.buf_rews.astype(np.float64)  # DummyVecEnv's rewards, else float32
    venv = recorder(vector)
    policy_kwargs = {
        "features_extractor_class": features,
        "net_arch": {"pi": list(cfg.policy.hidden), "vf": list(cfg.env.critic_hidden)},
    }
    model = TRPO(
        "MlpPolicy",
        venv,
        seed=seed,
        device="cpu",
        rollout_buffer_class=buffer,
        policy_kwargs=policy_kwargs,
        **arguments,
    )
    model.policy.double()
    return model, venv


def named(model, value: bool) -> list[torch.nn.Parameter]:
    """TRPO's value parameters (value=True) or its actor's, in its own order (log_std first)."""
    return [p for n, p in model.policy.named_parameters() if ("value" in n) == value]


def pgn_order(model) -> torch.Tensor:
    """The indices that take a vector over TRPO's actor parameters to pgn's order, the network's
    layers first and a Gaussian's log-stds last (pgn.TorchPolicy): (d,) long."""
    names = [(n, p.numel()) for n, p in model.policy.named_parameters() if "value" not in n]
    starts = np.cumsum([0] + [size for _, size in names])
    ranges = {n: range(starts[i], starts[i + 1]) for i, (n, _) in enumerate(names)}
    ordered = [n for n, _ in names if n != "log_std"] + [n for n, _ in names if n == "log_std"]
    return torch.tensor([i for n in ordered for i in ranges[n]])


def flat(parameters) -> torch.Tensor:
    return torch.cat([p.detach().reshape(-1).to(torch.float64) for p in parameters])


def swap(array: np.ndarray) -> torch.Tensor:
    """SB3's (T, N, ...) as pgn's (N, T, ...)."""
    return torch.as_tensor(np.swapaxes(np.asarray(array), 0, 1))


def _float32(x) -> np.ndarray:
    """As SB3's policies read observations: rounded to float32."""
    return np.asarray(x, dtype=np.float32).astype(np.float64)


def batch_of(model, steps: list) -> StepBatch:
    """The rollout in TRPO's buffer and its recorded steps (obs, rewards, dones, infos) as
    pgn's StepBatch: next_obs the terminal observation at an end, every step valid."""
    buffer = model.rollout_buffer
    T, N = buffer.rewards.shape
    following, rewards, terminated, truncated = [], [], [], []
    for obs, reward, done, infos in steps[-T:]:
        cut = np.array(
            [
                bool(d and info.get("TimeLimit.truncated", False))
                for d, info in zip(done, infos, strict=True)
            ]
        )
        ends = [
            info["terminal_observation"] if d else o
            for o, d, info in zip(obs, done, infos, strict=True)
        ]
        following.append(_float32(np.stack(ends)))
        rewards.append(reward.astype(np.float64))
        terminated.append(done & ~cut)
        truncated.append(cut)
    actions = swap(buffer.actions)
    if model.action_space.__class__.__name__ == "Discrete":
        actions = actions[..., 0].long()
    return StepBatch(
        obs=swap(_float32(buffer.observations)),
        actions=actions,
        rewards=swap(np.stack(rewards)),
        next_obs=swap(np.stack(following)),
        terminated=swap(np.stack(terminated)),
        truncated=swap(np.stack(truncated)),
        valid=torch.ones(N, T, dtype=torch.bool),
        age=torch.zeros(N, T, dtype=torch.long),  # read only by state_weighting=discounted
        before=torch.zeros(N, dtype=torch.float64),
    )


@contextmanager
def _recording_cg(record: dict, probe: torch.Tensor):
    """Replace TRPO's conjugate-gradient solver by one that records its right-hand side, its
    damped products along it and along `probe`, its start x_0, its result and s^T (F + lambda
    I) s, each from TRPO's own objects."""
    import sb3_contrib.trpo.trpo as trpo

    original = trpo.conjugate_gradient_solver

    def solver(product, b, max_iter=10, residual_tol=1e-10):
        record.update(
            gradient=b.detach().clone(),
            fisher_b=product(b).detach().clone(),
            fisher_probe=product(probe.to(b.dtype)).detach().clone(),
        )
        calls = []

        def counted(vector, **kwargs):
            calls.append(1)
            return product(vector, **kwargs)

        before = torch.get_rng_state()
        direction = original(counted, b, max_iter=max_iter, residual_tol=residual_tol)
        record["cg_iterations"] = len(calls) - 1  # the first product is b - A x_0's
        after = torch.get_rng_state()
        torch.set_rng_state(before)
        record["start"] = 1e-4 * torch.randn_like(b)  # the draw original made
        torch.set_rng_state(after)
        record["direction"] = direction.detach().clone()
        record["curvature"] = (direction @ product(direction)).item()
        return direction

    trpo.conjugate_gradient_solver = solver
    try:
        yield
    finally:
        trpo.conjugate_gradient_solver = original


def sb3_stages(model, seed: int, probe: torch.Tensor) -> tuple[dict, list]:
    """TRPO's train() on its buffer, recorded: its stages, and the minibatch orders its critic
    update drew (the global numpy RNG seeded by `seed`; the first permutation is the policy
    step's)."""
    buffer, record = model.rollout_buffer, {}
    M = buffer.buffer_size * buffer.n_envs
    draws = np.random.RandomState(seed)
    draws.permutation(M)
    orders = [torch.as_tensor(draws.permutation(M)) for _ in range(model.n_critic_updates)]
    record.update(
        values=swap(buffer.values).clone(),
        advantages=swap(buffer.advantages).clone(),
        rewards=swap(buffer.rewards).clone(),
    )
    actor, order = flat(named(model, False)), pgn_order(model)
    np.random.seed(seed)
    with _recording_cg(record, probe[torch.argsort(order)]):
        model.train()
    record["step"] = flat(named(model, False)) - actor
    for key in ("gradient", "fisher_b", "fisher_probe", "start", "direction", "step"):
        record[key] = record[key][order]
    record["actor"] = actor[order]
    record["scale"] = float(np.sqrt(2 * model.target_kl / record["curvature"]))
    record["critic"] = flat(named(model, True))
    return record, orders
