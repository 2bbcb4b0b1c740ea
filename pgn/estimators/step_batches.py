"""An actor-critic estimator on batches of steps (issue 23): one estimate feeds every direction,
so directions differ only in curvature.

Each direction estimate takes n_steps steps in each of N sub-environments, episodes ending and
restarting inside the batch (Gymnasium's next-step autoreset; the reset steps are no transitions
and are masked out). With env.episodes=restart every batch first resets its sub-environments
(their seeds from the iteration's): states late in episodes longer than n_steps are then never
sampled. With env.episodes=continue (pgn.estimators.episode_stream) a batch goes on from where
the last one stopped, as SB3's rollouts do, and the checkpoint holds the simulators' state.

From the batch's M valid steps, with advantages A_t and TD(lambda) returns R_t = V(s_t) + A_t
(pgn.estimators.advantages; V = 0 without a critic), state weights rho_t = 1 (`uniform`, what
TRPO and PPO optimise) or gamma^(age_t) (`discounted`, eq. (4): age_t the steps since the
episode's start), and A'_t the advantages normalised over the batch (optional):
    gradient   (1/M) sum_t rho_t A'_t grad log pi(a_t|s_t)                       eq. (4)
    H2 v       (1/M) sum_t rho_t W_t grad grad^T log pi(a_t|s_t) v               eq. (9)
    G v        (1/M) sum_t rho_t F(s_t) v,  the Fisher of the mean per-state KL when uniform
    K v        (1/M) sum_t F(s_t) v,  the mean per-state KL's Hessian whatever rho
(G, K and the surrogate's KL divided by a Gaussian head's n_actions under action_kl=mean: the KL
averaged over the action's dimensions, as sb3-contrib's TRPO takes it; H2 divided by the
rho-weighted mean |W_t| under h2_scale=mean, and by n_actions alike, so that constant weights
give -H2_GN the Fisher's scale and a CG damping of absolute size means for approximate Newton
what it means for natural gradient)
    surrogate  w' -> ((1/M) sum_t rho_t A'_t (pi_w'/pi_w - 1), mean_t KL(pi_w || pi_w'))
    objective  the mean undiscounted return of the episodes that ended in the batch (the return
               libraries report), or the mean of the sub-environments' reward sums if none did
where the curvature weights W_t (`h2_weights`) are
    q          R_t = Q-hat(s_t, a_t): where Q-hat >= 0, -H2's Gauss-Newton part is positive
               semidefinite for a log-concave head (and -H2 for a policy linear in w), but
               Q-hat has the rewards' sign
    q_shift    R_t - min_t R_t >= 0: H2[Q - b] = H2[Q] + b G for the constant b = min R, a shift
               towards natural gradient; -H2's Gauss-Newton part is positive semidefinite for a
               log-concave head, and -H2 itself for a policy linear in w
    advantage  A'_t: for a categorical head E_a[grad^2_z log pi] = -F_z does not depend on a, so
               the head's curvature cancels in expectation and leaves the network's term
    reward_to_go  the batch's discounted reward-to-go (lambda = 1, V = 0), the paper's sampled Q
Rescaling the rewards by c > 0 scales the gradient and H2 alike (and the critic learns c V),
so no approximate Newton direction changes; with normalised advantages the gradient is
rescaling-free itself. The critic is fitted after the estimate, to the returns R_t computed with
the V it had (so this iteration's gradient does not see the critic fitted on its own samples).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch.func import grad, vmap

from pgn.core.seeds import generator
from pgn.core.standard_error import mean_and_stderr
from pgn.core.statistics import Statistics
from pgn.estimators.advantages import gae
from pgn.estimators.critic import Critic
from pgn.policies.torch_policy import TorchPolicy

H2_WEIGHTS = ("q", "q_shift", "advantage", "reward_to_go")
ACTION_KLS = ("sum", "mean")
H2_SCALES = ("none", "mean")
STATE_WEIGHTINGS = ("uniform", "discounted")


@dataclass(frozen=True)
class StepBatch:
    """N sub-environments' T steps: obs and next_obs (N, T, *obs_shape), actions (N, T, ...),
    rewards (N, T) float64, terminated, truncated and valid (N, T) bool, age (N, T) long (steps
    since the episode's first), before (N,) float64 (the undiscounted rewards each
    sub-environment's episode had gathered before the batch, in scores: 0 after a reset), and
    scores (N, T) float64: the environment's own rewards where `rewards` are normalised (None:
    the rewards are its own)."""

    obs: torch.Tensor
    actions: torch.Tensor
    rewards: torch.Tensor
    next_obs: torch.Tensor
    terminated: torch.Tensor
    truncated: torch.Tensor
    valid: torch.Tensor
    age: torch.Tensor
    before: torch.Tensor
    scores: torch.Tensor | None = None

    def returns(self) -> torch.Tensor:
        """The undiscounted returns of the episodes that ended inside the batch, those begun
        before it included, in the environment's own rewards (`scores`, where rewards are
        normalised): (E,)."""
        ends = (self.terminated | self.truncated) & self.valid
        own = self.rewards if self.scores is None else self.scores
        running = torch.cumsum(own, 1)
        totals = []
        for n, t in ends.nonzero().tolist():
            start = t - int(self.age[n, t])
            earlier = running[n, start - 1] if start > 0 else -self.before[n]  # begun before
            totals.append(running[n, t] - earlier)
        return torch.stack(totals) if totals else torch.zeros(0, dtype=torch.float64)


@dataclass(frozen=True)
class Carry:
    """Where N sub-environments stand after a batch, for the next to go on from: observation
    (N, *obs_shape) float64, valid (N,) bool (False: the next step is the reset after an end),
    age (N,) long (the next step's age), sums (N,) float64 (the undiscounted rewards of each
    current episode so far)."""

    observation: torch.Tensor
    valid: torch.Tensor
    age: torch.Tensor
    sums: torch.Tensor


def collect(
    env, policy: TorchPolicy, params: torch.Tensor, seed: int, n_steps: int,
    carry: Carry | None = None,
) -> tuple[StepBatch, Carry]:  # fmt: skip
    """n_steps steps of each sub-environment of env (pgn.envs.gymnasium_env.GymnasiumVector),
    the actions sampled from a torch.Generator spawned from `seed` (numpy SeedSequence). Without
    a carry the sub-environments are first reset, with seeds spawned from `seed` too; with one
    they go on from it (the episodes' observations, ages and sums), as env left them. Returns
    the batch and where it stopped."""
    resets, actions_seed = np.random.SeedSequence(int(seed)).spawn(2)
    sampler = generator(int(actions_seed.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1)))
    if carry is None:
        observation = env.reset(resets.generate_state(env.num_envs).tolist())
        zeros = torch.zeros(env.num_envs, dtype=torch.float64)
        carry = Carry(observation, torch.ones(env.num_envs, dtype=torch.bool),
                      torch.zeros(env.num_envs, dtype=torch.long), zeros)  # fmt: skip
    observation, valid, age = carry.observation, carry.valid, carry.age
    before = sums = torch.where(valid, carry.sums, 0.0)
    rows = {k: [] for k in ("obs", "actions", "rewards", "next_obs", "terminated", "truncated",
                            "scores")}  # fmt: skip
    rows.update(valid=[], age=[])
    for _ in range(n_steps):
        action = policy.sample(params, observation, sampler)
        following, reward, terminated, truncated = env.transition(action)
        own = getattr(env, "scores", None)  # its own rewards where `reward` is normalised
        own = reward if own is None else own
        for key, value in (
            ("obs", observation),
            ("actions", action),
            ("rewards", reward),
            ("next_obs", following),
            ("scores", own),
            ("terminated", terminated & valid),
            ("truncated", truncated & valid),
            ("valid", valid),
            ("age", age),
        ):
            rows[key].append(value)  # fmt: skip
        ended = (terminated | truncated) & valid
        sums = torch.where(valid, sums + own, 0.0)
        age = torch.where(ended | ~valid, 0, age + 1)
        valid = ~ended  # the step after an end is the reset
        observation = following
    stacked = {key: torch.stack(value, 1) for key, value in rows.items()}
    for key in ("rewards", "scores"):
        stacked[key] = torch.where(stacked["valid"], stacked[key], 0.0)
    return StepBatch(**stacked, before=before), Carry(observation, valid, age, sums)


@dataclass(frozen=True)
class StepSampling:
    """Statistics from a stream's batches (module docstring; stream: a
    pgn.estimators.episode_stream.EpisodeStream), with a critic or without."""

    stream: object
    policy: TorchPolicy
    critic: Critic | None
    n_steps: int
    gamma: float = 0.99
    gae_lambda: float = 0.95
    state_weighting: str = "uniform"
    h2_weights: str = "q_shift"
    normalize_advantage: bool = True
    action_kl: str = "sum"
    h2_scale: str = "none"

    def __post_init__(self):
        if self.h2_scale not in H2_SCALES:
            raise ValueError(f"StepSampling: h2_scale must be one of {H2_SCALES}")
        if self.action_kl not in ACTION_KLS:
            raise ValueError(f"StepSampling: action_kl must be one of {ACTION_KLS}")
        if self.state_weighting not in STATE_WEIGHTINGS:
            raise ValueError(f"StepSampling: state_weighting must be one of {STATE_WEIGHTINGS}")
        if self.h2_weights not in H2_WEIGHTS:
            raise ValueError(f"StepSampling: h2_weights must be one of {H2_WEIGHTS}")
        if self.n_steps < 1:
            raise ValueError(f"StepSampling: n_steps must be >= 1, got {self.n_steps}")

    def weights(self, batch: StepBatch) -> dict[str, torch.Tensor]:
        """The (N, T) weights of the module docstring, 0 off the valid steps: `gradient`
        (rho A' / M), `h2` (rho W / M), `fisher` (rho / M), and `returns` R (the critic's
        targets)."""
        values = self._values(batch.obs)
        following = self._values(batch.next_obs)
        A, R = gae(batch.rewards, values, following, batch.terminated, batch.truncated,
                   batch.valid, self.gamma, self.gae_lambda)  # fmt: skip
        mask = batch.valid.to(torch.float64)
        M = mask.sum()
        rho = mask if self.state_weighting == "uniform" else mask * self.gamma**batch.age
        normalised = A
        if self.normalize_advantage:
            mean = (A * mask).sum() / M
            spread = (((A - mean) * mask) ** 2).sum() / (M - 1).clamp(min=1)
            normalised = mask * (A - mean) / (spread.sqrt() + 1e-8)
        if self.h2_weights == "q":
            curvature = R
        elif self.h2_weights == "q_shift":
            curvature = mask * (R - R[batch.valid].min())
        elif self.h2_weights == "advantage":
            curvature = normalised
        else:
            zeros = torch.zeros_like(values)
            curvature = gae(batch.rewards, zeros, zeros, batch.terminated, batch.truncated,
                            batch.valid, self.gamma, 1.0)[0]  # fmt: skip
        return {"gradient": rho * normalised / M, "h2": rho * curvature / M, "fisher": rho / M,
                "returns": R}  # fmt: skip

    def _values(self, obs: torch.Tensor) -> torch.Tensor:
        if self.critic is None:
            return torch.zeros(obs.shape[:2], dtype=torch.float64)
        return self.critic.values(obs)

    def __call__(self, params: torch.Tensor, seed: int) -> Statistics:
        self.policy.check_params(params)
        batch_seed, critic_seed = np.random.SeedSequence(int(seed)).generate_state(2).tolist()
        batch = self.stream.batch(self.policy, params, batch_seed, self.n_steps)
        w = self.weights(batch)
        N = batch.rewards.shape[0]
        per_env = vmap(grad(self.policy.weighted_log_likelihood), in_dims=(None, 0, 0, 0))(
            params, batch.obs, batch.actions, w["gradient"] * N
        )  # (N, d): each sub-environment's share, as if it were the only one
        gradient, gradient_error = mean_and_stderr(per_env)
        flat = lambda x: x.reshape(-1, *x.shape[2:])[batch.valid.reshape(-1)]  # noqa: E731
        obs, actions = flat(batch.obs), flat(batch.actions)
        c, h, f = flat(w["gradient"]), flat(w["h2"]), flat(w["fisher"])
        policy = self.policy
        per = self._kl_scale()
        spread = (h.abs().sum() / f.sum()).item()  # the rho-weighted mean |W_t|
        if self.h2_scale == "mean" and spread > 0:
            h = h * (per / spread)
        f = f * per
        uniform = torch.full_like(f, per / len(f))  # the mean per-state KL's weights

        returns = batch.returns()
        info = {"episodes": float(len(returns)), "steps": float(len(obs))}
        if len(returns):
            info["return"] = returns.mean().item()
        if self.critic is not None:
            info.update(self.critic.fit(obs, flat(w["returns"]), critic_seed))
        own = batch.rewards if batch.scores is None else batch.scores
        objective = returns.mean() if len(returns) else own.sum(1).mean()
        return Statistics(
            objective=objective,
            gradient=gradient,
            stderr=Statistics(objective=torch.tensor(float("nan")), gradient=gradient_error),
            samples=int(batch.valid.sum()),  # transitions; a reset step is none
            info=info,
            h2_product=lambda v: policy.likelihood_hvp(params, obs, actions, h, v),
            fisher_product=lambda v: policy.fisher_vector_product(params, obs, f, v),
            kl_product=lambda v: policy.fisher_vector_product(params, obs, uniform, v),
            h2_gn_product=lambda v: policy.likelihood_gn_product(params, obs, actions, h, v),
            surrogate=policy.surrogate(params, obs, actions, c, kl_scale=per),
        )

    def _kl_scale(self) -> float:
        """1 / n_actions for a Gaussian head under action_kl=mean, else 1."""
        gaussian = self.policy.head == "gaussian"
        return 1.0 / self.policy.n_actions if gaussian and self.action_kl == "mean" else 1.0
