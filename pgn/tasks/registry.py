"""The environments, registered in one place (issue 10). Each is a module of pgn.tasks that owns
    CONFIG                      its config dataclass (env.* is validated against it),
    check(env, cfg, checks)     its range checks (pgn.trainer.config.Checks names the failing key),
    task(env, context)          its Task (pgn.tasks.task.TaskContext),
and optionally batch(tasks, needs, needs_slope), a Batch for lanes that compute together;
FINAL_SAMPLES, the env key that sizes a final evaluation (`pgn evaluate --episodes`); and
READS_POLICY = True if it builds its policy from the `policy` group (elsewhere that group must
keep its defaults).
Adding an environment means such a module and its line below (its CONFIG is the env group's
option of that name: pgn.trainer.config.store_schemas); a problem of a user's own, outside pgn,
is `register`ed with its config dataclass and its task builder (docs/extending.md)."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from types import ModuleType, SimpleNamespace

ENVIRONMENTS = {
    "tabular": "pgn.tasks.tabular",
    "tetris": "pgn.tasks.tetris",
    "arm": "pgn.tasks.arm",
    "nonlinear": "pgn.tasks.nonlinear",
    "gymnasium": "pgn.tasks.gymnasium",
}


def environment(name: str) -> ModuleType | SimpleNamespace:
    """The module of env.name, or what `register` made of a user's task (KeyError if it is not
    registered; pgn.trainer.config names it first)."""
    entry = ENVIRONMENTS[name]
    return importlib.import_module(entry) if isinstance(entry, str) else entry


def _no_check(env, cfg, checks) -> None:
    """A user's config dataclass checks its own values, if it wants to (__post_init__)."""


def register(
    name: str,
    config: type,
    task: Callable,
    *,
    check: Callable = _no_check,
    provides: frozenset | None = None,
    products: frozenset = frozenset(),
) -> None:
    """Make env=name the problem `task(env, context) -> pgn.tasks.task.Task`, typed by the
    dataclass `config` (its `name` field defaults to `name`). `provides`: the dense Statistics
    fields its estimate fills (None: every curvature), `products`: those it gives as products
    only; the trainer refuses a direction that reads anything else, by name."""
    entry = SimpleNamespace(CONFIG=config, task=task, check=check, PRODUCTS=products)
    if provides is not None:
        entry.PROVIDES = frozenset(provides)
    ENVIRONMENTS[name] = entry
