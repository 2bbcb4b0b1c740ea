"""The directions the trainer builds by `optimiser.name`: one registry, filled by each direction's
own module (its last line) and open to a user's (`register`, docs/extending.md).

An entry holds the pure direction (Statistics -> Direction, its `needs` declared with
pgn.core.statistics.needs), its options (a DirectionOptions dataclass: the `optimiser` group's
schema for it, whose `arguments()` are the function's keyword arguments), whether it reads the
parameters w (EM: its M-step target minus w), and the one step rule it takes, if it takes only
one. The trainer checks the direction's needs against what the task provides
(pgn.tasks.registry) and never tests a name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from pgn.core.linalg import SCALES
from pgn.core.options import Options
from pgn.core.statistics import Direction, Statistics
from pgn.directions.held import held_fixed


@dataclass
class DirectionOptions(Options):
    """A direction without options of its own (steepest ascent, EM)."""

    GROUP = "optimiser"

    def reads(self, needs: frozenset) -> frozenset:
        """The Statistics fields the direction reads under these options: by default the
        `needs` its function declares."""
        return needs


@dataclass
class Floor(DirectionOptions):
    """The curvature safeguard's eigenvalue floor, relative to the largest |eigenvalue|
    (pgn.core.linalg.safeguarded_solve)."""

    floor: float = 1e-8

    def check(self) -> None:
        self.require("floor", 0 < self.floor < 1, "must lie in (0, 1)")


@dataclass
class ConjugateGradient(DirectionOptions):
    """The Hessian-free directions' stopping rule and damping (pgn.core.linalg.conjugate_gradient):
    CG on A + lambda I, lambda = cg_damping (cg_damping_scale absolute, sb3-contrib TRPO's) or
    cg_damping x A's curvature along grad U (relative), stops at |residual|^2 < cg_tolerance
    (cg_tolerance_scale absolute, TRPO's residual_tol) or |residual| <= cg_tolerance x |grad U|
    (relative), or after cg_iterations products (0: d). The absolute scales are TRPO's; runs
    written before these keys used the relative ones."""

    ADDED = ("cg_tolerance", "cg_iterations", "cg_damping")
    FORMER = {"cg_damping_scale": "relative", "cg_tolerance_scale": "relative"}

    cg_tolerance: float = 1e-10
    cg_iterations: int = 0
    cg_damping: float = 0.0
    cg_damping_scale: str = "absolute"
    cg_tolerance_scale: str = "absolute"

    def check(self) -> None:
        self.require("cg_tolerance", 0 < self.cg_tolerance < 1, "must lie in (0, 1)")
        self.require("cg_iterations", self.cg_iterations >= 0, "must be >= 0")
        self.require("cg_damping", self.cg_damping >= 0, "must be >= 0")
        for key in ("cg_damping_scale", "cg_tolerance_scale"):
            self.require(key, getattr(self, key) in SCALES, f"one of {SCALES}")

    def arguments(self) -> dict:
        return {
            "tolerance": self.cg_tolerance,
            "max_iterations": self.cg_iterations or None,
            "damping": self.cg_damping,
            "damping_scale": self.cg_damping_scale,
            "tolerance_scale": self.cg_tolerance_scale,
        }


@dataclass(frozen=True)
class Entry:
    function: Callable[..., Direction]
    options: type[DirectionOptions]  # the optimiser group's schema for this direction
    reads_params: bool = False  # called as function(stats, params, ...)
    step: str | None = None  # the only step rule (step.name) it takes, if any

    @property
    def needs(self) -> frozenset:
        return self.function.needs

    @property
    def products(self) -> bool:
        """Whether curvature products (Statistics.h2_product, fisher_product) suffice."""
        return getattr(self.function, "products", False)


DIRECTIONS: dict[str, Entry] = {}


def register(
    name: str,
    function: Callable[..., Direction],
    options: type[DirectionOptions] = DirectionOptions,
    *,
    reads_params: bool = False,
    step: str | None = None,
) -> None:
    """Make `function` the direction of optimiser=name (it must declare its needs), called with
    `options.arguments()` as keyword arguments."""
    if not hasattr(function, "needs"):
        raise ValueError(
            f"register: direction {name!r} declares no needs; decorate it with "
            "pgn.core.statistics.needs(...)"
        )
    DIRECTIONS[name] = Entry(function, options, reads_params, step)


def needs(optimiser: DirectionOptions) -> frozenset:
    """The Statistics fields the direction of these options reads."""
    return optimiser.reads(DIRECTIONS[optimiser.name].needs)


def build(
    optimiser: DirectionOptions,
) -> Callable[[Statistics, torch.Tensor, torch.Tensor | None], Direction]:
    """(stats, params, held) -> Direction for the typed optimiser options; held: the indices of
    the parameters kept fixed (the arm's noise protocols), or None."""
    entry = DIRECTIONS[optimiser.name]
    arguments = optimiser.arguments()
    if entry.reads_params:
        base = lambda stats, params: entry.function(stats, params, **arguments)  # noqa: E731
    else:
        base = lambda stats, params: entry.function(stats, **arguments)  # noqa: E731

    def choose(stats, params, held):
        if held is None:
            return base(stats, params)
        return held_fixed(base, stats, params, held, restrict=not entry.reads_params)

    return choose
