"""Typed configuration: the structured configs Hydra validates, and their start-up checks.

Groups (conf/): env/, optimiser/, step/, seeds/, policy/ (env=gymnasium's network),
experiment/. `env` is typed per environment: its `name` selects the dataclass it is validated
against (ENVIRONMENTS), so a misspelt key or a wrong type fails at start-up with the key's name.
`validate` then checks every value's range.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

from omegaconf import MISSING, DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from pgn.steps.line_search import INITIALISATIONS, METHODS

OPTIMISERS = ("steepest", "natural", "em", "approximate_newton", "diagonal_newton", "newton",
              "gauss_newton", "diagonal_gauss_newton", "approximate_newton_cg",
              "natural_cg")  # fmt: skip
CONJUGATE_GRADIENT = ("approximate_newton_cg", "natural_cg")  # Hessian-free: optimiser.cg_*
STEPS = ("fixed", "inverse_sqrt", "linear_anneal", "step_set", "line_search")


class RunError(ValueError):
    """A run cannot go on; the message says why and what to do. The CLI prints it, exit code 2."""


class ConfigError(RunError):
    """A configuration value is invalid; the message names the key and the value."""


@dataclass
class TabularEnvConfig:
    name: str = "tabular"
    n_states: int = 12  # S
    n_actions: int = 4  # A
    n_features: int = 6  # d, the Gibbs policy's parameters
    gamma: float = 0.9  # discount, in [0, 1)
    branching: int = 3  # successors per (s, a)
    reward_density: float = 0.25  # fraction of (s, a) pairs that pay U[0, 1]
    estimator: str = "exact"  # exact | forward
    horizon: int = 60  # forward sampling: trajectory length (gamma^H truncation)
    n_trajectories: int = 100  # forward sampling: trajectories per direction estimate
    evaluation_trajectories: int = 200  # forward sampling: trajectories per step-set score
    init_scale: float = 0.5  # w0 ~ N(0, init_scale^2 I)


@dataclass
class TetrisEnvConfig:
    name: str = "tetris"
    width: int = 10  # board columns
    height: int = 20  # board rows
    features: str = "bertsekas"  # bertsekas (2W + 1) | dellacherie (6)
    direction_games: int = 1000  # complete games per direction estimate (Algorithm 1)
    evaluation_games: int = 1000  # games per step size of the step-size set
    final_games: int = 1000  # fresh games that evaluate the final policy (Gibbs and greedy)
    initial: list[float] = field(default_factory=list)  # w0; empty: -1 on holes, 0 elsewhere
    max_placements: int = 0  # cap on a game's placements (0: none; a capped game is biased)
    threads: int = 1  # numba threads playing the games


@dataclass
class ArmEnvConfig:
    name: str = "arm"
    links: int = 3  # N; the policy has N x 2N + N + 1 parameters (22 for N = 3)
    dt: float = 0.1  # time step of the zero-order-hold discretisation
    horizon: int = 100  # H
    initial_variance: float = 0.05  # initial-state covariance entries ~ U[0, this]
    transition_variance: float = 0.05  # transition-noise covariance entries ~ U[0, this]
    reward_variance: float = 0.1  # the Gaussian reward's covariance, times I
    noise: str = "learned"  # the policy's sigma: learned | fixed (at its initial value) | two_phase
    noise_release: int = 150  # two_phase: the first iteration at which sigma is learned


@dataclass
class NonlinearEnvConfig:
    name: str = "nonlinear"
    horizon: int = 80  # H
    n_trajectories: int = 50  # forward-sampled trajectories per direction estimate
    evaluation_trajectories: int = 200  # per evaluate() call (step sets; unused by schedules)
    final_trajectories: int = 2000  # fresh trajectories that evaluate the final policy
    sigma_eps: float = 2.0  # std of the perturbation eps (not in the paper; EM steps scale with it)
    noise: float = 0.02  # std of kappa
    start_noise: float = 0.001  # std of the start state's noise around (0, 1)
    radius: float = 0.1  # reward 1 inside this ball around the origin
    w_low: list[float] = field(default_factory=lambda: [0.0, -8.0])  # w0 ~ U[w_low, w_high]
    w_high: list[float] = field(default_factory=lambda: [60.0, 0.0])


@dataclass
class GymnasiumEnvConfig:
    name: str = "gymnasium"
    id: str = "CartPole-v1"  # a registered Gymnasium id: Box observations, Discrete or Box actions
    num_envs: int = 16  # episodes per direction estimate, one per sub-environment, side by side
    vectorization: str = "sync"  # gymnasium.vector: sync (this process) | async (a process each)
    max_steps: int = 500  # steps per episode at most (episodes end earlier when they end)
    gamma: float = 0.99  # discount of the objective and of the reward-to-go weights
    baseline: str = "none"  # none | mean: reward-to-go minus its mean over the episodes at t
    reward_offset: float = 0.0  # added to every reward (non-negative weights; see the estimator)
    evaluation_episodes: int = 16  # per evaluate() call (step sets)
    final_episodes: int = 64  # fresh episodes that evaluate the final policy


ENVIRONMENTS: dict[str, type] = {
    "tabular": TabularEnvConfig,
    "tetris": TetrisEnvConfig,
    "arm": ArmEnvConfig,
    "nonlinear": NonlinearEnvConfig,
    "gymnasium": GymnasiumEnvConfig,
}
HESSIAN_FREE = ("steepest", *CONJUGATE_GRADIENT)  # what env=gymnasium's network policies run
NOISE_PROTOCOLS = ("learned", "fixed", "two_phase")
STOCHASTIC_ONLY = ("steepest", "natural", "diagonal_newton", "approximate_newton",
                   "gauss_newton", "diagonal_gauss_newton", *CONJUGATE_GRADIENT)  # fmt: skip


@dataclass
class OptimiserConfig:
    name: str = "approximate_newton"  # one of OPTIMISERS
    floor: float = 1e-8  # eigenvalue floor of the curvature safeguard, relative to the largest
    cg_tolerance: float = 1e-10  # the CG optimisers stop at |residual| <= this x |grad U|
    cg_iterations: int = 0  # the CG optimisers' most curvature products (0: d)


@dataclass
class StepConfig:
    name: str = "line_search"  # one of STEPS
    alpha: float = 1.0  # fixed / inverse_sqrt / linear_anneal
    candidates: list[float] = field(default_factory=lambda: [0.1, 0.5, 1.0, 2.0, 4.0])  # step_set
    method: str = "halving"  # line_search: halving | interpolation | cubic | bisection | wolfe
    initialisation: str = "double"  # line_search: first trial = double | quadratic
    initial: float = 1.0  # line_search: first trial step of the first iteration
    c1: float = 1e-4  # line_search: Armijo constant
    c2: float = 0.9  # line_search: curvature constant (bisection, wolfe)
    first_trial_max: float | None = 1.0  # line_search: bound on the first trial (minFunc's 1)
    max_step: float | None = None  # line_search: cap on every trial step (None: no cap)
    max_evaluations: int = 60  # line_search: objective evaluations per search


@dataclass
class PolicyConfig:
    """The network of env=gymnasium's pgn.TorchPolicy (the other environments have their own)."""

    name: str = "mlp"
    hidden: list[int] = field(default_factory=lambda: [64, 64])  # widths of the hidden layers
    activation: str = "tanh"  # tanh | relu
    log_std: str = "state_independent"  # Gaussian head (Box actions): state_independent | learned


@dataclass
class SeedsConfig:
    master: int = 0  # the one seed every random stream derives from
    n_experiments: int = 8  # rows of the seed matrices (repetitions)
    repetition: int = 0  # which row this run uses
    # rows repetition .. repetition + lanes - 1 run side by side in one process (pgn.train), each
    # in RUN_DIR/seeds.repetition=K, each bit for bit the run it would be alone
    lanes: int = 1
    tuning: int = 0  # the last `tuning` rows are tuning instances, disjoint from the evaluated ones


@dataclass
class Config:
    env: Any = MISSING
    optimiser: OptimiserConfig = field(default_factory=OptimiserConfig)
    step: StepConfig = field(default_factory=StepConfig)
    seeds: SeedsConfig = field(default_factory=SeedsConfig)
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    name: str = "single"  # experiment name: the run directory's parent under runs/
    iterations: int = 20  # training iterations
    threads: int = 1  # torch intra-op threads (1: see paper-notes on this VM)
    resume: bool = False  # continue the checkpoint in the run directory
    progress: bool = True  # tqdm progress bar on stderr
    tensorboard: bool = True  # write TensorBoard events to <run>/tb
    checkpoint_every: int = 1  # iterations between checkpoints (always after the last one)
    # deterministic runs only: stop once U has not risen by more than patience_tolerance x |U|
    # (relative; 0: any rise) for this many iterations in a row (null: never; a run still stops
    # when its line search cannot move w)
    patience: int | None = None
    patience_tolerance: float = 0.0
    # history.jsonl rows: full (every diagnostic and the parameters) or compact (the objective,
    # the step and the time: 10x smaller, for 10,000-iteration runs by the hundred)
    history: str = "full"
    # an experiment preset's sweeps for pgn.experiments.reproduce (the paper's grids live in the
    # presets; no effect on a single run): nonlinear {optimiser: {step: rule, alpha: [scales]}},
    # arm {tuning_iterations: n, optimisers: [the line-search optimisers]}
    sweeps: dict[str, Any] = field(default_factory=dict)


def flat_keys(tree: dict, prefix: str = "") -> dict:
    """A nested config as {"dotted.key": value}."""
    flat = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            flat.update(flat_keys(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def _fail(key: str, value, requirement: str):
    raise ConfigError(f"config: {key}={value!r} is invalid: {requirement}")


def _check(cfg, key: str, ok: bool, requirement: str):
    if not ok:
        _fail(key, OmegaConf.select(cfg, key), requirement)


def _sampled(cfg, objective: str, remedy: str):
    """A sampled objective takes no line search (it needs a deterministic one)."""
    ok = cfg.step.name != "line_search"
    _check(cfg, "step.name", ok, f"the {objective} objective is sampled: use {remedy}")


def typed_env(cfg: DictConfig):
    """cfg.env validated against the dataclass its `name` selects."""
    name = OmegaConf.select(cfg, "env.name")
    if name not in ENVIRONMENTS:
        _fail("env.name", name, f"must be one of {sorted(ENVIRONMENTS)}")
    try:
        merged = OmegaConf.merge(OmegaConf.structured(ENVIRONMENTS[name]), cfg.env)
    except OmegaConfBaseException as error:
        reason = error.msg.splitlines()[0]
        key = f"env.{error.full_key}" if error.full_key else "env"
        raise ConfigError(f"config: {key} is invalid: {reason}") from None
    return OmegaConf.to_object(merged)


def _finite(cfg: DictConfig, env) -> None:
    """Every real value, alone or in a list, is finite (inf and nan pass range checks like
    `> 0`)."""
    plain = {key: OmegaConf.to_container(cfg[key]) for key in ("optimiser", "step")}
    nodes = {**plain, "env": vars(env)}
    for prefix, values in nodes.items():
        for key, value in values.items():
            items = list(value) if isinstance(value, list | tuple) else [value]
            if any(isinstance(v, float) and not math.isfinite(v) for v in items):
                _fail(f"{prefix}.{key}", value, "must be finite")


def validate(cfg: DictConfig):
    """Check every value's range; returns the typed env config."""
    env = typed_env(cfg)
    _finite(cfg, env)
    cores = os.cpu_count() or 1
    _check(cfg, "optimiser.name", cfg.optimiser.name in OPTIMISERS, f"one of {OPTIMISERS}")
    _check(cfg, "optimiser.floor", 0 < cfg.optimiser.floor < 1, "must lie in (0, 1)")
    _check(cfg, "optimiser.cg_tolerance", 0 < cfg.optimiser.cg_tolerance < 1, "must lie in (0, 1)")
    _check(cfg, "optimiser.cg_iterations", cfg.optimiser.cg_iterations >= 0, "must be >= 0")
    _check(cfg, "step.name", cfg.step.name in STEPS, f"one of {STEPS}")
    _check(cfg, "step.alpha", cfg.step.alpha > 0, "must be > 0")
    _check(cfg, "step.candidates", len(cfg.step.candidates) > 0, "must be non-empty")
    if any(not c > 0 for c in cfg.step.candidates):
        _fail("step.candidates", list(cfg.step.candidates), "every candidate must be > 0")
    _check(cfg, "step.initial", cfg.step.initial > 0, "must be > 0")
    _check(cfg, "step.method", cfg.step.method in METHODS, f"one of {METHODS}")
    _check(
        cfg,
        "step.initialisation",
        cfg.step.initialisation in INITIALISATIONS,
        f"one of {INITIALISATIONS}",
    )
    _check(cfg, "step.c1", 0 < cfg.step.c1 < cfg.step.c2, "must lie in (0, step.c2)")
    _check(cfg, "step.c2", cfg.step.c2 < 1, "must lie in (step.c1, 1)")
    for key in ("first_trial_max", "max_step"):
        value = cfg.step[key]
        ok = value is None or (math.isfinite(value) and value > 0)
        _check(cfg, f"step.{key}", ok, "must be null or a finite number > 0")
    _check(cfg, "step.max_evaluations", cfg.step.max_evaluations >= 1, "must be >= 1")
    _check(cfg, "seeds.master", cfg.seeds.master >= 0, "must be >= 0")
    _check(cfg, "seeds.n_experiments", cfg.seeds.n_experiments >= 1, "must be >= 1")
    _check(
        cfg,
        "seeds.repetition",
        0 <= cfg.seeds.repetition < cfg.seeds.n_experiments,
        f"must lie in [0, seeds.n_experiments={cfg.seeds.n_experiments})",
    )
    last = cfg.seeds.repetition + cfg.seeds.lanes
    _check(
        cfg,
        "seeds.lanes",
        cfg.seeds.lanes >= 1 and last <= cfg.seeds.n_experiments,
        f"must be >= 1 with seeds.repetition + seeds.lanes <= seeds.n_experiments="
        f"{cfg.seeds.n_experiments}",
    )
    _check(cfg, "checkpoint_every", cfg.checkpoint_every >= 1, "must be >= 1")
    _check(cfg, "patience", cfg.patience is None or cfg.patience >= 1, "must be null or >= 1")
    tolerance = cfg.patience_tolerance
    _check(cfg, "patience_tolerance", 0 <= tolerance < 1, "must lie in [0, 1)")
    _check(cfg, "history", cfg.history in ("full", "compact"), "full or compact")
    _check(
        cfg,
        "seeds.tuning",
        0 <= cfg.seeds.tuning < cfg.seeds.n_experiments,
        f"must lie in [0, seeds.n_experiments={cfg.seeds.n_experiments})",
    )
    _check(cfg, "iterations", cfg.iterations >= 1, "must be >= 1")
    _check(cfg, "threads", 1 <= cfg.threads <= cores, f"must lie in [1, {cores}] (the cores)")
    if env.name == "tabular":
        _check(cfg, "env.n_states", env.n_states >= 2, "must be >= 2")
        _check(cfg, "env.n_actions", env.n_actions >= 2, "must be >= 2")
        _check(cfg, "env.n_features", env.n_features >= 1, "must be >= 1")
        gib = 8 * env.n_states * env.n_actions * env.n_features**2 / 2**30  # per-pair Hessians
        _check(
            cfg,
            "env.n_features",
            gib <= 8,
            f"the exact statistics' per-(state, action) Hessians would need {gib:.3g} GiB "
            "(at most 8 GiB here)",
        )
        _check(cfg, "env.gamma", 0 <= env.gamma < 1, "must lie in [0, 1)")
        _check(cfg, "env.branching", 1 <= env.branching <= env.n_states, "in [1, env.n_states]")
        _check(cfg, "env.reward_density", 0 < env.reward_density <= 1, "must lie in (0, 1]")
        _check(cfg, "env.estimator", env.estimator in ("exact", "forward"), "exact or forward")
        _check(cfg, "env.horizon", env.horizon >= 1, "must be >= 1")
        _check(cfg, "env.n_trajectories", env.n_trajectories >= 2, "must be >= 2")
        _check(cfg, "env.evaluation_trajectories", env.evaluation_trajectories >= 2, ">= 2")
        _check(cfg, "env.init_scale", env.init_scale >= 0, "must be >= 0")
    if env.name == "tetris":
        _check(cfg, "env.width", 4 <= env.width <= 30, "must lie in [4, 30]")
        _check(cfg, "env.height", 4 <= env.height <= 58, "must lie in [4, 58]")
        _check(
            cfg,
            "env.features",
            env.features in ("bertsekas", "dellacherie"),
            "bertsekas or dellacherie",
        )
        for key in ("direction_games", "evaluation_games", "final_games"):
            _check(cfg, f"env.{key}", getattr(env, key) >= 2, "must be >= 2")
        _check(cfg, "env.max_placements", env.max_placements >= 0, "must be >= 0")
        _check(
            cfg, "env.threads", 1 <= env.threads <= cores, f"must lie in [1, {cores}] (the cores)"
        )
        expected = 2 * env.width + 1 if env.features == "bertsekas" else 6
        _check(
            cfg,
            "env.initial",
            len(env.initial) in (0, expected),
            f"needs {expected} weights for {env.features} features (or none)",
        )
        _check(
            cfg,
            "optimiser.name",
            cfg.optimiser.name in STOCHASTIC_ONLY,
            f"Tetris's streamed estimator supports {STOCHASTIC_ONLY} (no EM samples, no H)",
        )
        _sampled(cfg, "Tetris", "step=step_set")
    if env.name == "arm":
        _check(cfg, "env.links", 1 <= env.links <= 10, "must lie in [1, 10]")
        _check(cfg, "env.dt", env.dt > 0, "must be > 0")
        _check(cfg, "env.horizon", env.horizon >= 1, "must be >= 1")
        for key in ("initial_variance", "transition_variance", "reward_variance"):
            _check(cfg, f"env.{key}", getattr(env, key) > 0, "must be > 0")
        _check(cfg, "env.noise", env.noise in NOISE_PROTOCOLS, f"one of {NOISE_PROTOCOLS}")
        _check(cfg, "env.noise_release", env.noise_release >= 1, "must be >= 1")
    if env.name == "nonlinear":
        _check(cfg, "env.horizon", env.horizon >= 1, "must be >= 1")
        for key in ("n_trajectories", "evaluation_trajectories", "final_trajectories"):
            _check(cfg, f"env.{key}", getattr(env, key) >= 2, "must be >= 2")
        for key in ("sigma_eps", "noise", "radius"):
            _check(cfg, f"env.{key}", getattr(env, key) > 0, "must be > 0")
        _check(cfg, "env.start_noise", env.start_noise >= 0, "must be >= 0")
        _check(cfg, "env.w_low", len(env.w_low) == 2 and len(env.w_high) == 2, "2 values each")
        _sampled(cfg, "nonlinear", "a schedule or step=step_set")
    default_policy = OmegaConf.structured(PolicyConfig)
    if env.name != "gymnasium" and cfg.policy != default_policy:
        _fail("policy", OmegaConf.to_container(cfg.policy), f"env={env.name} has its own policy")
    if env.name == "gymnasium":
        _check(cfg, "env.num_envs", env.num_envs >= 2, "must be >= 2")
        _check(cfg, "env.vectorization", env.vectorization in ("sync", "async"), "sync or async")
        _check(cfg, "env.max_steps", env.max_steps >= 1, "must be >= 1")
        _check(cfg, "env.gamma", 0 < env.gamma <= 1, "must lie in (0, 1]")
        _check(cfg, "env.baseline", env.baseline in ("none", "mean"), "none or mean")
        for key in ("evaluation_episodes", "final_episodes"):
            _check(cfg, f"env.{key}", getattr(env, key) >= 2, "must be >= 2")
        _check(cfg, "policy.name", cfg.policy.name == "mlp", "mlp")
        _check(cfg, "policy.hidden", all(h >= 1 for h in cfg.policy.hidden), "widths >= 1")
        _check(cfg, "policy.activation", cfg.policy.activation in ("tanh", "relu"), "tanh or relu")
        _check(
            cfg,
            "policy.log_std",
            cfg.policy.log_std in ("state_independent", "learned"),
            "state_independent or learned",
        )
        _check(
            cfg,
            "optimiser.name",
            cfg.optimiser.name in HESSIAN_FREE,
            f"a network policy runs {HESSIAN_FREE} (no d x d curvature is formed)",
        )
        _sampled(cfg, "Gymnasium", "a schedule or step=step_set")
    if cfg.optimiser.name == "em" and cfg.step.name != "fixed":
        _fail("step.name", cfg.step.name, "EM takes its M-step whole: use step=fixed (alpha 1)")
    if cfg.step.name == "line_search" and env.name == "tabular" and env.estimator != "exact":
        _fail(
            "step.name",
            cfg.step.name,
            "a line search needs a deterministic objective "
            "(env.estimator=exact); use step=step_set for sampled estimates",
        )
    return env
