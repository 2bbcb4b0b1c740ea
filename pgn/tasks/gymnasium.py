"""Any Gymnasium environment with a network policy (issue 10): pgn.TorchPolicy over an MLP,
episodes on gymnasium.vector, and the episodic estimator's matrix-free H2 and Fisher."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import torch

from pgn.core.errors import ConfigError
from pgn.core.seeds import generator
from pgn.core.standard_error import mean_and_stderr
from pgn.envs.gymnasium_env import GymnasiumVector, time_limit
from pgn.envs.normalization import EPSILON, Normalised, RunningMoments
from pgn.estimators.critic import Critic
from pgn.estimators.episode_stream import EPISODES, EpisodeStream
from pgn.estimators.episodes import EpisodeSampling
from pgn.estimators.step_batches import (
    ACTION_KLS,
    H2_SCALES,
    H2_WEIGHTS,
    STATE_WEIGHTINGS,
    StepSampling,
)
from pgn.policies.mlp import INITS, mlp
from pgn.policies.torch_policy import TorchPolicy
from pgn.steps.base import sampled
from pgn.tasks.task import Task, TaskContext


@dataclass
class GymnasiumEnvConfig:
    """env=gymnasium: any registered Gymnasium environment on gymnasium.vector (env.id=Acrobot-v1),
    with the network of the policy group; its objective is sampled, so its directions are the
    Hessian-free ones and steepest ascent, and its steps take no line search."""

    name: str = "gymnasium"
    id: str = "CartPole-v1"  # a registered Gymnasium id: Box observations, Discrete or Box actions
    num_envs: int = 16  # episodes per direction estimate, one per sub-environment, side by side
    vectorization: str = "sync"  # gymnasium.vector: sync (this process) | async (a process each)
    # steps per episode at most, training and evaluation alike (a TimeLimit that truncates
    # them); None: the environment's own time limit (its registration's max_episode_steps)
    max_steps: int | None = None
    gamma: float = 0.99  # discount of the objective and of the reward-to-go weights
    baseline: str = "none"  # none | mean: reward-to-go minus its mean over the episodes at t
    reward_offset: float = 0.0  # added to every reward (non-negative weights; see the estimator)
    evaluation_episodes: int = 16  # per evaluate() call (step sets)
    final_episodes: int = 64  # fresh episodes that evaluate the final policy
    # the direction's estimator: episodes (pgn.estimators.episodes: reward-to-go weights, one
    # whole episode per sub-environment) | steps (pgn.estimators.step_batches: n_steps steps per
    # sub-environment, GAE advantages, a critic if asked, the curvature weights h2_weights)
    rollout: str = "episodes"
    n_steps: int = 512  # rollout=steps: steps of each sub-environment a direction
    # rollout=steps: restart (every batch resets its sub-environments) | continue (episodes go on
    # across batches, as in SB3; the checkpoint holds the simulators: sync, classic control and
    # MuJoCo; pgn.estimators.episode_stream)
    episodes: str = "continue"
    state_weighting: str = "uniform"  # rollout=steps: uniform (TRPO, PPO) | discounted (eq. 4)
    critic: str = "none"  # rollout=steps: none (V = 0) | mlp (pgn.estimators.critic)
    critic_hidden: list[int] = field(default_factory=lambda: [64, 64])
    critic_lr: float = 1e-3  # Adam's learning rate
    critic_epochs: int = 10  # passes over each batch
    critic_minibatch: int = 128  # TRPO's batch_size
    critic_init: str = "uniform"  # uniform | orthogonal (SB3's: gain sqrt 2, 1 on V's output)
    gae_lambda: float = 0.95  # rollout=steps: GAE's lambda (1: Monte Carlo with bootstrap)
    normalize_advantage: bool = True  # rollout=steps: the gradient's advantages, per batch
    h2_weights: str = "q_shift"  # rollout=steps: q | q_shift | advantage | reward_to_go
    # rollout=steps: a Gaussian head's KL (the trust region's, and natural gradient's Fisher)
    # over its action dimensions: mean (sb3-contrib's TRPO) | sum (the joint distribution's)
    action_kl: str = "mean"
    # rollout=steps: H2's scale: mean (divided by the weights' mean |W|, as action_kl divides K:
    # constant weights give the Fisher's scale, so optimiser.cg_damping means what it means for
    # natural gradient) | none
    h2_scale: str = "mean"
    # rollout=steps: VecNormalize's running normalisation (pgn.envs.normalization), its moments
    # in the checkpoint and frozen in evaluation: of the observations, clipped to +-clip_obs,
    # and of the rewards by the discounted return's spread, clipped to +-clip_reward
    norm_obs: bool = True
    norm_reward: bool = False
    clip_obs: float = 10.0
    clip_reward: float = 10.0

    ADDED: ClassVar = (
        "rollout",
        "n_steps",
        "state_weighting",
        "critic",
        "critic_hidden",
        "critic_lr",
        "critic_epochs",
        "gae_lambda",
        "normalize_advantage",
        "h2_weights",
        "norm_reward",
        "critic_init",
        "clip_obs",
        "clip_reward",
    )
    # runs written before these keys (or their present defaults) took the KL's sum, H2
    # unscaled, raw observations, episodes restarted every batch and minibatches of 64
    FORMER: ClassVar = {
        "action_kl": "sum",
        "h2_scale": "none",
        "norm_obs": False,
        "episodes": "restart",
        "critic_minibatch": 64,
    }


CONFIG = GymnasiumEnvConfig
FINAL_SAMPLES = "final_episodes"  # the key `pgn evaluate --episodes` sets
READS_POLICY = True  # its network is the `policy` group's (policy=mlp)
# a network policy forms no d x d matrix: H2 and the Fisher as products only
PROVIDES = frozenset()
PRODUCTS = frozenset({"h2", "h2_gn", "fisher", "surrogate"})


def check(env: GymnasiumEnvConfig, cfg, checks) -> None:
    """env's ranges (`checks` names the key that fails)."""
    checks.require("env.num_envs", env.num_envs >= 2, "must be >= 2")
    checks.require("env.vectorization", env.vectorization in ("sync", "async"), "sync or async")
    checks.require("env.max_steps", env.max_steps is None or env.max_steps >= 1, "must be >= 1")
    checks.require("env.gamma", 0 < env.gamma <= 1, "must lie in (0, 1]")
    checks.require("env.baseline", env.baseline in ("none", "mean"), "none or mean")
    for key in ("evaluation_episodes", "final_episodes"):
        checks.require(f"env.{key}", getattr(env, key) >= 2, "must be >= 2")
    whole = env.evaluation_episodes % env.num_envs == 0  # else a batch's rest is played unused
    checks.require("env.evaluation_episodes", whole, f"a multiple of env.num_envs={env.num_envs}")
    checks.require("policy.name", cfg.policy.name == "mlp", "mlp")
    checks.require("policy.hidden", all(h >= 1 for h in cfg.policy.hidden), "widths >= 1")
    checks.require("policy.activation", cfg.policy.activation in ("tanh", "relu"), "tanh or relu")
    checks.require("policy.init", cfg.policy.init in INITS, f"one of {INITS}")
    checks.require(
        "policy.log_std",
        cfg.policy.log_std in ("state_independent", "learned"),
        "state_independent or learned",
    )
    checks.sampled("Gymnasium", "a schedule, step=step_set, kl_radius or trust_region")
    _check_steps(env, checks)
    _check_id(env, checks)


# the keys only the step estimator reads: refused at a value other than the default with
# rollout=episodes
STEPS_ONLY = (
    *("episodes", "action_kl", "h2_scale", "norm_obs", "norm_reward", "clip_obs"),
    *("clip_reward", "state_weighting", "critic", "critic_init", "gae_lambda"),
    *("normalize_advantage", "h2_weights"),
)


def _check_steps(env: GymnasiumEnvConfig, checks) -> None:
    """The step estimator's keys (env.rollout=steps), and their refusal with the episodic one."""
    checks.require("env.rollout", env.rollout in ("episodes", "steps"), "episodes or steps")
    checks.require("env.n_steps", env.n_steps >= 2, "must be >= 2")
    checks.require(
        "env.state_weighting", env.state_weighting in STATE_WEIGHTINGS, f"one of {STATE_WEIGHTINGS}"
    )
    checks.require("env.critic", env.critic in ("none", "mlp"), "none or mlp")
    checks.require("env.critic_hidden", all(h >= 1 for h in env.critic_hidden), "widths >= 1")
    checks.require("env.critic_lr", env.critic_lr > 0, "must be > 0")
    checks.require("env.critic_epochs", env.critic_epochs >= 1, "must be >= 1")
    checks.require("env.critic_minibatch", env.critic_minibatch >= 1, "must be >= 1")
    checks.require("env.critic_init", env.critic_init in INITS, f"one of {INITS}")
    checks.require("env.gae_lambda", 0 <= env.gae_lambda <= 1, "must lie in [0, 1]")
    checks.require("env.h2_weights", env.h2_weights in H2_WEIGHTS, f"one of {H2_WEIGHTS}")
    checks.require("env.action_kl", env.action_kl in ACTION_KLS, f"one of {ACTION_KLS}")
    checks.require("env.h2_scale", env.h2_scale in H2_SCALES, f"one of {H2_SCALES}")
    for key in ("clip_obs", "clip_reward"):
        checks.require(f"env.{key}", getattr(env, key) > 0, "must be > 0")
    checks.require("env.episodes", env.episodes in EPISODES, f"one of {EPISODES}")
    continuing = env.rollout != "steps" or env.episodes != "continue" or env.vectorization == "sync"
    checks.require(
        "env.episodes",
        continuing,
        "continue needs env.vectorization=sync (pgn saves the simulators' state from this process)",
    )
    if env.rollout == "episodes":
        for key in STEPS_ONLY:  # the episodic estimator reads none of them
            default = getattr(GymnasiumEnvConfig, key)
            checks.require(
                f"env.{key}",
                getattr(env, key) == default,
                "rollout=steps only (env.rollout=episodes)",
            )


def _check_id(env: GymnasiumEnvConfig, checks) -> None:
    """The reward offset's bound, and env.id: one Gymnasium can make, with a time limit."""
    bound = MAX_REWARD_OFFSET
    ok = abs(env.reward_offset) <= bound
    checks.require(
        "env.reward_offset",
        ok,
        f"must lie in [-{bound:g}, {bound:g}] (curvature "
        "weights of the order offset x max_steps overflow beyond)",
    )
    problem = unknown_id(env.id)
    if problem:
        checks.fail("env.id", env.id, problem)
    limited = env.max_steps is not None or time_limit(env.id) is not None
    checks.require(
        "env.max_steps",
        limited,
        f"env.id={env.id!r} has no time limit of its own: "
        "give env.max_steps, the steps an episode may last",
    )


MAX_REWARD_OFFSET = 1e6


def unknown_id(env_id: str) -> str | None:
    """Why Gymnasium cannot make `env_id` (its module missing, or no such id), or None."""
    import importlib

    import gymnasium

    module, _, _ = env_id.rpartition(":")
    try:
        if module:  # "module:Id" registers Id on import
            importlib.import_module(module)
        gymnasium.spec(env_id)
    except (ImportError, gymnasium.error.Error) as error:
        return f"Gymnasium cannot make it ({type(error).__name__}: {str(error).splitlines()[0]})"
    return None


def network_policy(vector: GymnasiumVector, policy_config, init_seed: int) -> TorchPolicy:
    """policy=mlp on the environment's spaces: a categorical head for Discrete actions, a
    diagonal Gaussian one for a Box."""
    head = "categorical" if vector.discrete else "gaussian"
    learned = head == "gaussian" and policy_config.log_std == "learned"
    outputs = vector.n_actions * (2 if learned else 1)
    sizes = [math.prod(vector.obs_shape), *policy_config.hidden, outputs]
    module = mlp(sizes, policy_config.activation, init_seed, policy_config.init, head_gain=0.01)
    if len(vector.obs_shape) > 1:
        module = torch.nn.Sequential(torch.nn.Flatten(), module)
    return TorchPolicy(module, head, vector.n_actions, policy_config.log_std)


def task(env: GymnasiumEnvConfig, context: TaskContext) -> Task:
    try:
        vector = GymnasiumVector(env.id, env.num_envs, env.vectorization, env.max_steps)
    except ValueError as error:
        raise ConfigError(f"config: {error}") from None
    policy = network_policy(vector, context.policy, context.init_seed)
    moments = _moments(env, vector)
    played = Normalised(vector, moments["observations"], None, False, env.gamma, env.clip_obs)
    evaluated = played if any(moments.values()) else vector  # frozen moments, if any
    offsets = (env.gamma, env.baseline, env.reward_offset)
    sampling = EpisodeSampling(evaluated, policy, vector.time_limit, *offsets)
    estimate, critic, stream = lambda params, seed: sampling(params, seed), None, None  # noqa: E731
    if env.rollout == "steps":
        estimate, critic, stream = _step_estimator(env, vector, policy, context.init_seed, moments)

    def returns(params, seed, episodes):  # `episodes` fresh ones, num_envs at a time
        """(discounted, undiscounted) returns (episodes,) each, and the samples drawn."""
        rounds = -(-episodes // env.num_envs)
        seeds = torch.randint(0, 2**62, (rounds,), generator=generator(seed), dtype=torch.int64)
        played = [sampling.returns(params, s) for s in seeds.tolist()]
        discounted = torch.cat([v for v, _, _ in played])[:episodes]
        undiscounted = torch.cat([u for _, u, _ in played])[:episodes]
        return discounted, undiscounted, sum(n for _, _, n in played)

    def evaluate(params, seed):
        values, _, samples = returns(params, seed, env.evaluation_episodes)
        return sampled(values, samples)

    def final(params, seed):
        discounted, undiscounted, _ = returns(params, seed, env.final_episodes)
        (mean, stderr), (plain, plain_stderr) = map(mean_and_stderr, (discounted, undiscounted))
        return {
            "objective": mean.item(),
            "objective_stderr": stderr.item(),
            "undiscounted_return": plain.item(),
            "undiscounted_return_stderr": plain_stderr.item(),
        }

    def close():
        vector.close()
        if stream is not None and stream.env is not vector:
            stream.env.close()

    carries = stream is not None and env.episodes == "continue"
    learns = critic is not None or carries or any(moments.values())
    state, restore = _learned(critic, stream, moments)
    return Task(
        initial=policy.initial(),
        estimate=estimate,
        evaluate=evaluate,
        exact=None,
        final=final,
        close=close,
        state=state if learns else None,
        restore=restore if learns else None,
    )


def _learned(critic: Critic | None, stream: EpisodeStream | None, moments: dict):
    """(state, restore) of what a run learns as it goes, for its checkpoint: the critic's keys
    at the top level, the running episodes under "episodes", the normalisations' moments under
    "normalisation"."""

    def state() -> dict:
        kept = {key: m.state() for key, m in moments.items() if m is not None}
        return {
            **(critic.state() if critic else {}),
            "episodes": stream.state() if stream else None,
            "normalisation": kept,
        }

    def restore(saved: dict) -> None:
        if critic:
            critic.restore(saved)
        if stream is not None:
            stream.restore(saved.get("episodes"))
        for key, kept in saved.get("normalisation", {}).items():
            moments[key].restore(kept)

    return state, restore


def _moments(env: GymnasiumEnvConfig, vector: GymnasiumVector) -> dict:
    """{"observations", "rewards"}: the running moments env.norm_obs and env.norm_reward ask
    for (pgn.envs.normalization), each None if not asked (and with rollout=episodes)."""
    steps = env.rollout == "steps"
    return {
        "observations": RunningMoments(vector.obs_shape) if steps and env.norm_obs else None,
        "rewards": RunningMoments() if steps and env.norm_reward else None,
    }


def frozen_observations(env: GymnasiumEnvConfig, saved_task: dict | None):
    """observations (N, *obs_shape) -> what a run's policy reads: normalised by the moments in
    its checkpoint's task state (`saved_task`) where env.norm_obs, else as they are."""
    kept = (saved_task or {}).get("normalisation", {}).get("observations")
    if kept is None:
        return lambda observation: observation
    moments = RunningMoments()
    moments.restore(kept)
    scale = (moments.var + EPSILON).sqrt()
    return lambda observation: ((observation - moments.mean) / scale).clamp(
        -env.clip_obs, env.clip_obs
    )


def _step_estimator(env: GymnasiumEnvConfig, vector, policy, init_seed: int, moments: dict):
    """rollout=steps: (StepSampling, its Critic or None, its EpisodeStream)."""
    critic = None
    if env.critic == "mlp":
        seed = int(np.random.SeedSequence([init_seed, 1]).generate_state(1)[0])
        critic = Critic(
            vector.obs_shape,
            list(env.critic_hidden),
            env.critic_lr,
            env.critic_epochs,
            env.critic_minibatch,
            seed,
            env.critic_init,
        )
    stream = _stream(env, vector, moments)
    return step_sampling(env, stream, policy, critic), critic, stream


def step_sampling(env: GymnasiumEnvConfig, stream, policy, critic) -> StepSampling:
    """The step estimator env's keys configure, on `stream`'s batches."""
    return StepSampling(
        stream,
        policy,
        critic,
        env.n_steps,
        env.gamma,
        env.gae_lambda,
        env.state_weighting,
        env.h2_weights,
        env.normalize_advantage,
        env.action_kl,
        env.h2_scale,
    )


def _stream(env: GymnasiumEnvConfig, vector: GymnasiumVector, moments: dict) -> EpisodeStream:
    """The step estimator's sub-environments: the evaluation's with `restart` and nothing
    normalised, else their own (evaluating would reset the running episodes, and must read the
    normalisations' moments without updating them)."""
    if env.episodes == "restart" and not any(moments.values()):
        return EpisodeStream(vector, "restart")
    mode = "sync" if env.episodes == "continue" else env.vectorization
    own = GymnasiumVector(env.id, env.num_envs, mode, env.max_steps)
    if any(moments.values()):
        own = Normalised(
            own,
            moments["observations"],
            moments["rewards"],
            True,
            env.gamma,
            env.clip_obs,
            env.clip_reward,
        )
    try:
        return EpisodeStream(own, env.episodes)
    except ValueError as error:
        own.close()
        raise ConfigError(f"config: {error}") from None
