"""The environments, registered in one place (issue 10). Each is a module of pgn.tasks that owns
    CONFIG                      its config dataclass (env.* is validated against it),
    check(env, cfg, checks)     its range checks (pgn.trainer.config.Checks names the failing key),
    task(env, context)          its Task (pgn.tasks.task.TaskContext),
and optionally batch(tasks, needs, needs_slope), a Batch for lanes that compute together;
FINAL_SAMPLES, the env key that sizes a final evaluation (`pgn evaluate --episodes`); and
READS_POLICY = True if it builds its policy from the `policy` group (elsewhere that group must
keep its defaults).
Adding an environment means such a module, its line below and conf/env/<name>.yaml."""

from __future__ import annotations

import importlib
from types import ModuleType

ENVIRONMENTS = {
    "tabular": "pgn.tasks.tabular",
    "tetris": "pgn.tasks.tetris",
    "arm": "pgn.tasks.arm",
    "nonlinear": "pgn.tasks.nonlinear",
    "gymnasium": "pgn.tasks.gymnasium",
}


def environment(name: str) -> ModuleType:
    """The module of env.name (KeyError if it is not registered; pgn.trainer.config names it
    first)."""
    return importlib.import_module(ENVIRONMENTS[name])
