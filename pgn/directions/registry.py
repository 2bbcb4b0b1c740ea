"""The directions the trainer builds by `optimiser.name`: one registry, filled by each direction's
own module (its last line) and open to a user's (`register`, docs/extending.md).

An entry holds the pure direction (Statistics -> Direction, its `needs` declared with
pgn.core.statistics.needs), how its keyword arguments come from the optimiser config, whether it
reads the parameters w (EM: its M-step target minus w), and the one step rule it takes, if it
takes only one. The trainer checks the direction's needs against what the task provides
(pgn.tasks.registry) and never tests a name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import torch

from pgn.core.statistics import Direction, Statistics
from pgn.directions.held import held_fixed


@dataclass(frozen=True)
class Entry:
    function: Callable[..., Direction]
    arguments: Callable[[Any], dict]  # the optimiser config -> the function's keyword arguments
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


def no_arguments(optimiser) -> dict:
    return {}


def floor(optimiser) -> dict:
    """The eigenvalue floor of the curvature safeguard (pgn.core.linalg)."""
    return {"floor": optimiser.floor}


def conjugate_gradient(optimiser) -> dict:
    """The Hessian-free directions' stopping rule and damping
    (pgn.core.linalg.conjugate_gradient)."""
    return {
        "tolerance": optimiser.cg_tolerance,
        "max_iterations": optimiser.cg_iterations or None,  # 0: d products
        "damping": optimiser.cg_damping,
    }


def register(
    name: str,
    function: Callable[..., Direction],
    arguments: Callable[[Any], dict] = no_arguments,
    *,
    reads_params: bool = False,
    step: str | None = None,
) -> None:
    """Make `function` the direction of optimiser.name=name (it must declare its needs)."""
    if not hasattr(function, "needs"):
        raise ValueError(
            f"register: direction {name!r} declares no needs; decorate it with "
            "pgn.core.statistics.needs(...)"
        )
    DIRECTIONS[name] = Entry(function, arguments, reads_params, step)


def build(optimiser) -> Callable[[Statistics, torch.Tensor, torch.Tensor | None], Direction]:
    """(stats, params, held) -> Direction for the optimiser config; held: the indices of the
    parameters kept fixed (the arm's noise protocols), or None."""
    entry = DIRECTIONS[optimiser.name]
    arguments = entry.arguments(optimiser)
    if entry.reads_params:
        base = lambda stats, params: entry.function(stats, params, **arguments)  # noqa: E731
    else:
        base = lambda stats, params: entry.function(stats, **arguments)  # noqa: E731

    def choose(stats, params, held):
        if held is None:
            return base(stats, params)
        return held_fixed(base, stats, params, held, restrict=not entry.reads_params)

    return choose
