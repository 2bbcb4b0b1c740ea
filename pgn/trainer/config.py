"""Typed configuration: the structured configs Hydra validates, and their start-up checks.

Groups (conf/): env/, optimiser/, step/, seeds/, policy/ (env=gymnasium's network),
experiment/. `env` is typed per environment: its `name` selects the environment's module
(pgn.tasks.registry), whose dataclass it is validated against, so a misspelt key or a wrong
type fails at start-up with the key's name. `validate` then checks every value's range: the
common keys here, env.* by the environment's own `check`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, fields
from typing import Any

from omegaconf import MISSING, DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

import pgn.directions  # noqa: F401  (its modules fill the registry)
import pgn.steps  # noqa: F401  (likewise)
from pgn.core.errors import ConfigError, RunError
from pgn.core.statistics import CURVATURES
from pgn.directions.registry import DIRECTIONS
from pgn.steps.line_search import INITIALISATIONS, METHODS
from pgn.steps.registry import STEPS
from pgn.tasks.registry import ENVIRONMENTS, environment

__all__ = ["Config", "ConfigError", "RunError", "validate"]


MEMORY_GIB = 8  # the most one array a config implies may take (the machine has 24 GiB)
SEED_MATRICES_GIB = 1  # the direction and step seed matrices, n_experiments x iterations each


@dataclass
class OptimiserConfig:
    name: str = "approximate_newton"  # a registered direction (pgn.directions.registry)
    floor: float = 1e-8  # eigenvalue floor of the curvature safeguard, relative to the largest
    cg_tolerance: float = 1e-10  # the CG optimisers stop at |residual| <= this x |grad U|
    cg_iterations: int = 0  # the CG optimisers' most curvature products (0: d)
    cg_damping: float = 0.0  # the CG optimisers' damping, relative (pgn.core.linalg)


@dataclass
class StepConfig:
    name: str = "line_search"  # a registered step rule (pgn.steps.registry)
    alpha: float = 1.0  # fixed / inverse_sqrt / linear_anneal
    candidates: list[float] = field(default_factory=lambda: [0.1, 0.5, 1.0, 2.0, 4.0])  # step_set
    tolerance: float = 0.0  # step_set: smallest candidate within this many s.e. of the best
    method: str = "halving"  # line_search: halving | interpolation | cubic | bisection | wolfe
    initialisation: str = "double"  # line_search: first trial = double | quadratic
    initial: float = 1.0  # line_search: first trial step of the first iteration
    c1: float = 1e-4  # line_search: Armijo constant
    c2: float = 0.9  # line_search: curvature constant (bisection, wolfe)
    first_trial_max: float | None = 1.0  # line_search: bound on the first trial (minFunc's 1)
    max_step: float | None = None  # line_search: cap on every trial step (None: no cap)
    max_evaluations: int = 60  # line_search: objective evaluations per search
    max_kl: float = 0.01  # kl_radius: the mean KL divergence a step moves the policy by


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
    # rows repetition .. repetition + lanes - 1 run side by side in one process (pgn.trainer.loop),
    # each in RUN_DIR/seeds.repetition=K, each bit for bit the run it would be alone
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
    # stop after the iteration at which the run's state-action samples (estimates and step
    # rules, samples/total) reach this (null: no budget); for comparisons at equal experience
    samples_budget: int | None = None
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


def typed_env(cfg: DictConfig):
    """cfg.env validated against the dataclass of the environment its `name` selects (its module
    in pgn.tasks.registry)."""
    name = OmegaConf.select(cfg, "env.name")
    if name not in ENVIRONMENTS:
        _fail("env.name", name, f"must be one of {sorted(ENVIRONMENTS)}")
    try:
        merged = OmegaConf.merge(OmegaConf.structured(environment(name).CONFIG), cfg.env)
    except OmegaConfBaseException as error:
        reason = error.msg.splitlines()[0]
        key = f"env.{error.full_key}" if error.full_key else "env"
        raise ConfigError(f"config: {key} is invalid: {reason}") from None
    return OmegaConf.to_object(merged)


@dataclass(frozen=True)
class Checks:
    """What an environment's check(env, cfg, checks) calls; each raises a ConfigError that names
    the key and its value."""

    cfg: DictConfig

    def require(self, key: str, ok: bool, requirement: str) -> None:
        _check(self.cfg, key, ok, requirement)

    def fail(self, key: str, value, requirement: str) -> None:
        _fail(key, value, requirement)

    def fits(self, key: str, gib: float, what: str) -> None:
        """`what`, whose size `key` sets, needs `gib` GiB: at most MEMORY_GIB."""
        ok = gib <= MEMORY_GIB
        _check(
            self.cfg, key, ok, f"{what} would need {gib:.3g} GiB (at most {MEMORY_GIB} GiB here)"
        )

    def sampled(self, objective: str, remedy: str) -> None:
        """A sampled objective takes no line search (it needs a deterministic one)."""
        ok = self.cfg.step.name != "line_search"
        _check(self.cfg, "step.name", ok, f"the {objective} objective is sampled: use {remedy}")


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


def _known_keys(cfg: DictConfig) -> None:
    """No top-level key outside Config (Hydra's `+key=value` adds one that nothing reads)."""
    known = {f.name for f in fields(Config)}
    for key in cfg:
        if key not in known:
            _fail(
                str(key),
                OmegaConf.select(cfg, str(key)),
                f"no such key; the keys are {sorted(known)}",
            )


BOOLEAN_WORDS = ("true", "false")


def check_overrides(cfg: DictConfig, overrides: list[str]) -> None:
    """A boolean key set on the command line takes true or false, not a number that OmegaConf
    would read as one (progress=2 is True)."""
    for override in overrides:
        key, sep, value = override.lstrip("+~").partition("=")
        if sep and isinstance(OmegaConf.select(cfg, key), bool):
            if value.strip().lower() not in BOOLEAN_WORDS:
                _fail(key, value, "must be true or false")


def _seed_matrices(cfg: DictConfig) -> None:
    """The direction and step seed matrices (pgn.core.seeds.SeedPlan) must fit before they are
    drawn."""
    n, k = cfg.seeds.n_experiments, cfg.iterations
    gib = 2 * 16 * n * k / 2**30  # two int64 matrices, drawn as uint64 words
    if gib > SEED_MATRICES_GIB:
        key = "iterations" if k >= n else "seeds.n_experiments"
        _fail(key, OmegaConf.select(cfg, key),
              f"the seed matrices (seeds.n_experiments={n} x iterations={k}) would need "
              f"{gib:.3g} GiB (at most {SEED_MATRICES_GIB} GiB)")  # fmt: skip


def _check_optimiser_and_step(cfg: DictConfig) -> None:
    """The optimiser's and the step rule's ranges."""
    _check(cfg, "optimiser.name", cfg.optimiser.name in DIRECTIONS, f"one of {sorted(DIRECTIONS)}")
    _check(cfg, "optimiser.floor", 0 < cfg.optimiser.floor < 1, "must lie in (0, 1)")
    _check(cfg, "optimiser.cg_tolerance", 0 < cfg.optimiser.cg_tolerance < 1, "must lie in (0, 1)")
    _check(cfg, "optimiser.cg_iterations", cfg.optimiser.cg_iterations >= 0, "must be >= 0")
    _check(cfg, "optimiser.cg_damping", cfg.optimiser.cg_damping >= 0, "must be >= 0")
    _check(cfg, "step.name", cfg.step.name in STEPS, f"one of {sorted(STEPS)}")
    _check(cfg, "step.alpha", cfg.step.alpha > 0, "must be > 0")
    _check(cfg, "step.candidates", len(cfg.step.candidates) > 0, "must be non-empty")
    if any(not c > 0 for c in cfg.step.candidates):
        _fail("step.candidates", list(cfg.step.candidates), "every candidate must be > 0")
    _check(cfg, "step.tolerance", 0 <= cfg.step.tolerance < math.inf, "must be finite and >= 0")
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
    _check(cfg, "step.max_kl", cfg.step.max_kl > 0, "must be > 0")


def validate(cfg: DictConfig):
    """Check every value's range; returns the typed env config."""
    _known_keys(cfg)
    env = typed_env(cfg)
    _finite(cfg, env)
    cores = os.cpu_count() or 1
    _check_optimiser_and_step(cfg)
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
    budget = cfg.samples_budget
    _check(cfg, "samples_budget", budget is None or budget >= 1, "must be null or >= 1")
    _check(cfg, "history", cfg.history in ("full", "compact"), "full or compact")
    _check(
        cfg,
        "seeds.tuning",
        0 <= cfg.seeds.tuning < cfg.seeds.n_experiments,
        f"must lie in [0, seeds.n_experiments={cfg.seeds.n_experiments})",
    )
    _check(cfg, "iterations", cfg.iterations >= 1, "must be >= 1")
    _seed_matrices(cfg)
    _check(cfg, "threads", 1 <= cfg.threads <= cores, f"must lie in [1, {cores}] (the cores)")
    module = environment(env.name)
    module.check(env, cfg, Checks(cfg))
    default_policy = OmegaConf.structured(PolicyConfig)
    if not getattr(module, "READS_POLICY", False) and cfg.policy != default_policy:
        _fail("policy", OmegaConf.to_container(cfg.policy), f"env={env.name} has its own policy")
    _provided(cfg, env.name, module)
    only = DIRECTIONS[cfg.optimiser.name].step
    if only is not None and cfg.step.name != only:
        _fail("step.name", cfg.step.name, f"optimiser={cfg.optimiser.name} takes step={only}")
    return env


def _provided(cfg: DictConfig, env_name: str, module) -> None:
    """What the direction and the step rule read is what the task provides: its PROVIDES (dense
    Statistics fields, default all of CURVATURES) or, where products suffice, its PRODUCTS."""
    dense = frozenset(getattr(module, "PROVIDES", CURVATURES))
    products = frozenset(getattr(module, "PRODUCTS", ()))
    direction, rule = DIRECTIONS[cfg.optimiser.name], STEPS[cfg.step.name]
    for key, needs, by_products in (("optimiser.name", direction.needs, direction.products),
                                    ("step.name", rule.needs, True)):  # fmt: skip
        available = dense | products if by_products else dense
        missing = sorted(needs - available)
        if missing:
            extra = f" and products of {sorted(products)}" if products else ""
            how = " as matrices" if missing[0] in products else ""
            _fail(key, OmegaConf.select(cfg, key),
                  f"it reads Statistics.{', '.join(missing)}, which env={env_name} does not "
                  f"provide{how} (it provides {sorted(dense)}{extra})")  # fmt: skip
