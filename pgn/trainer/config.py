"""Typed configuration: the structured configs Hydra validates, and their start-up checks.

Groups: env, optimiser and step hold one option per registered component (pgn.tasks.registry,
pgn.directions.registry, pgn.steps.registry), whose dataclass is the option's schema in Hydra's
ConfigStore (store_schemas) and its only list of defaults; seeds and policy (env=gymnasium's
network) likewise; conf/ holds presets only (step/, optimiser/, env/gymnasium, experiment/).
A misspelt key or a wrong type fails at composition with the key's name (Hydra's error), or in
`typed` for a config built otherwise.
`validate` then checks every value's range: the common keys here, a direction's and a step
rule's in their dataclass (pgn.core.options), env.* by the environment's own `check`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar

from omegaconf import MISSING, DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

import pgn.directions  # noqa: F401  (its modules fill the registry)
import pgn.steps  # noqa: F401  (likewise)
from pgn.core.errors import ConfigError, RunError
from pgn.core.statistics import CURVATURES
from pgn.directions.registry import DIRECTIONS
from pgn.steps.registry import STEPS
from pgn.tasks.registry import ENVIRONMENTS, environment

__all__ = ["Config", "ConfigError", "RunError", "validate"]


MEMORY_GIB = 8  # the most one array a config implies may take (the machine has 24 GiB)
SEED_MATRICES_GIB = 1  # the direction and step seed matrices, n_experiments x iterations each


@dataclass
class PolicyConfig:
    """The network of env=gymnasium's pgn.TorchPolicy (the other environments have their own): a
    multilayer perceptron, with a categorical head for Discrete actions and a diagonal Gaussian
    one for Box actions; hidden=[] is a linear policy."""

    name: str = "mlp"
    hidden: list[int] = field(default_factory=lambda: [64, 64])  # widths of the hidden layers
    activation: str = "tanh"  # tanh | relu
    log_std: str = "state_independent"  # Gaussian head (Box actions): state_independent | learned
    init: str = "uniform"  # uniform (torch.nn.Linear's) | orthogonal (SB3's; pgn.policies.mlp)


@dataclass
class SeedsConfig:
    HARMLESS: ClassVar = ("n_experiments",)  # the seed plan's rows are prefix-stable
    ADDED: ClassVar = ("lanes",)

    master: int = 0  # the one seed every random stream derives from
    n_experiments: int = 8  # rows of the seed matrices (repetitions)
    repetition: int = 0  # which row this run uses
    # rows repetition .. repetition + lanes - 1 run side by side in one process (pgn.trainer.loop),
    # each in RUN_DIR/seeds.repetition=K, each bit for bit the run it would be alone
    lanes: int = 1
    tuning: int = 0  # the last `tuning` rows are tuning instances, disjoint from the evaluated ones


@dataclass
class Config:
    """The root. env, optimiser and step are typed by the option their group selects (its
    component's dataclass, stored as that option in Hydra's ConfigStore by store_schemas)."""

    # not part of a run's identity (shadow: adds logged keys, changes no number)
    RUN_ONLY: ClassVar = ("resume", "progress", "sweeps", "shadow")
    # change no number: may differ between a run and its resumption (`iterations` may grow too,
    # except under a schedule of the run's length)
    HARMLESS: ClassVar = ("tensorboard", "threads", "checkpoint_every", "history")
    ADDED: ClassVar = ("patience", "patience_tolerance", "samples_budget", "policy")

    env: Any = MISSING
    optimiser: Any = MISSING
    step: Any = MISSING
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
    # directions computed from each iteration's statistics and sized by the run's step rule,
    # logged as shadow/<name>/* but never taken (pgn.trainer.shadow): {name: optimiser config}
    shadow: dict[str, Any] = field(default_factory=dict)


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


REGISTRIES = {"optimiser": DIRECTIONS, "step": STEPS}  # env: pgn.tasks.registry
PRESETS = Path(__file__).resolve().parents[1] / "conf"  # pgn/conf: the presets' yaml


def schema(group: str, name: str) -> type:
    """The dataclass of option `name` of config group `group` (env, optimiser or step)."""
    if group == "env":
        return environment(name).CONFIG
    return REGISTRIES[group][name].options


def _names(group: str) -> list[str]:
    return sorted(ENVIRONMENTS if group == "env" else REGISTRIES[group])


def typed(cfg: DictConfig, group: str, kind: str | None = None):
    """cfg[group] (a dotted path) validated against the dataclass of the component its `name`
    selects among `kind`'s (default: group's own; shadow.<name> is an optimiser), checked
    (Options.check), as that dataclass's instance: a misspelt key or a wrong type fails with the
    key's name."""
    kind = kind or group
    node, name = OmegaConf.select(cfg, group), OmegaConf.select(cfg, f"{group}.name")
    if name not in _names(kind):
        _fail(f"{group}.name", name, f"must be one of {_names(kind)}")
    known = {item.name for item in fields(schema(kind, name))}
    for key in node:  # Hydra's `+env.key=...` appends to a typed node
        if key not in known:
            raise ConfigError(
                f"config: {group}.{key} is invalid: Key {key!r} not in "
                f"{schema(kind, name).__name__!r} (its keys: {sorted(known)})"
            )
    try:
        merged = OmegaConf.merge(OmegaConf.structured(schema(kind, name)), node)
    except OmegaConfBaseException as error:
        reason = error.msg.splitlines()[0]
        key = f"{group}.{error.full_key}" if error.full_key else group
        raise ConfigError(f"config: {key} is invalid: {reason}") from None
    return OmegaConf.to_object(merged)


def without_other_components_keys(cfg: DictConfig) -> DictConfig:
    """cfg with the optimiser's and the step's keys that their components' dataclasses do not
    have left out: a run saved when every direction and step rule shared one config dataclass
    recorded all their keys, and its own component never read the others'."""
    for group in REGISTRIES:
        name = OmegaConf.select(cfg, f"{group}.name")
        if name in REGISTRIES[group]:
            known = {item.name for item in fields(schema(group, name))}
            for key in [k for k in cfg[group] if k not in known]:
                cfg[group].pop(key)
    return cfg


def store_schemas() -> None:
    """Every registered direction, step rule and environment as an option of its config group in
    Hydra's ConfigStore (`optimiser=natural`), its dataclass as the schema: the defaults live in
    the dataclass alone, and Hydra refuses a misspelt key or a wrong type by name. Call it again
    after registering a component of your own, before composing."""
    from hydra.core.config_store import ConfigStore

    store = ConfigStore.instance()
    store.store(group="policy", name="mlp", node=PolicyConfig)
    store.store(group="seeds", name="default", node=SeedsConfig)
    for group in ("env", *REGISTRIES):
        for name in _names(group):
            # a preset conf/<group>/<name>.yaml takes the option's place and reaches its
            # dataclass as `/schema/<group>@<group>: <name>` (conf/env/gymnasium.yaml)
            preset = (PRESETS / group / f"{name}.yaml").exists()
            where = f"schema/{group}" if preset else group
            store.store(group=where, name=name, node=schema(group, name)(name=name))


def unnamed_keys() -> list[str]:
    """The keys a sweep's job directories leave out (hydra.job.config.override_dirname, through
    the resolver pgn.unnamed_keys): the run-only keys and the harmless keys of the root and the
    seeds, which may differ between a run and its resumption. An environment's harmless keys
    still name a level (tetris_claim's env.threads=1), so directories stay as written."""
    seeds = [f"seeds.{key}" for key in SeedsConfig.HARMLESS]
    return [*Config.RUN_ONLY, *Config.HARMLESS, *seeds]


def identity_rules(cfg: DictConfig) -> tuple[frozenset, dict]:
    """(harmless, added) of the run's config: the dotted keys that change no number, and the
    keys added after runs were written with the value that reproduces those runs (ADDED: the
    default, a group like policy standing for all its keys; FORMER: the value given), as each
    dataclass declares them."""
    nodes = {"": Config, "seeds.": SeedsConfig, "policy.": PolicyConfig}
    nodes.update({f"{g}.": schema(g, cfg[g].name) for g in ("env", *REGISTRIES)})
    harmless, added = set(), {}
    for prefix, node in nodes.items():
        harmless |= {prefix + key for key in getattr(node, "HARMLESS", ())}
        defaults = flat_keys(
            OmegaConf.to_container(OmegaConf.structured(node), throw_on_missing=False)
        )
        for key in getattr(node, "ADDED", ()):
            added.update({prefix + k: v for k, v in defaults.items()
                          if k == key or k.startswith(key + ".")})  # fmt: skip
        added.update({prefix + k: v for k, v in getattr(node, "FORMER", {}).items()})
    return frozenset(harmless), added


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


def _finite(env) -> None:
    """Every real value of env, alone or in a list, is finite (inf and nan pass range checks
    like `> 0`; the Options of directions and step rules check their own)."""
    for key, value in vars(env).items():
        items = list(value) if isinstance(value, list | tuple) else [value]
        if any(isinstance(v, float) and not math.isfinite(v) for v in items):
            _fail(f"env.{key}", value, "must be finite")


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


def validate(cfg: DictConfig):
    """Check every value's range; returns the typed env config. cfg's optimiser and step become
    their typed nodes, complete with their defaults (what config.yaml and a checkpoint record)."""
    _known_keys(cfg)
    env = typed(cfg, "env")
    _finite(env)
    for group in REGISTRIES:
        cfg[group] = OmegaConf.structured(typed(cfg, group))
    cores = os.cpu_count() or 1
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
    reads = typed(cfg, "optimiser").reads(direction.needs)
    for key, needs, by_products in (("optimiser.name", reads, direction.products),
                                    ("step.name", rule.needs, True)):  # fmt: skip
        available = dense | products if by_products else dense
        missing = sorted(needs - available)
        if missing:
            extra = f" and products of {sorted(products)}" if products else ""
            how = " as matrices" if missing[0] in products else ""
            _fail(key, OmegaConf.select(cfg, key),
                  f"it reads Statistics.{', '.join(missing)}, which env={env_name} does not "
                  f"provide{how} (it provides {sorted(dense)}{extra})")  # fmt: skip
