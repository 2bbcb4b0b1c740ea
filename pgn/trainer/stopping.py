"""When a run stops before its last iteration: a deterministic run whose search cannot move w
(it would repeat the iteration exactly, unless its held parameters change later: two_phase),
one whose exact objective has not risen for `patience` iterations (if asked), and any run whose
samples reached `samples_budget`."""

from __future__ import annotations

import torch

# a deterministic search that stopped for one of these with alpha = 0 would repeat itself exactly
STALLED = ("no_progress", "best_found", "not_ascent", "not_finite_start")


def same(a: torch.Tensor | None, b: torch.Tensor | None) -> bool:
    return (a is None and b is None) or (a is not None and b is not None and torch.equal(a, b))


def flatness(state: dict, task, stats, value, tolerance: float) -> tuple[int, float | None]:
    """(flat, anchor) after an iteration that ends at U = value: anchor is U where it last rose
    by more than tolerance x |anchor| (relative; 0: any rise), flat the iterations since. An
    estimated objective never counts as flat (patience is for deterministic runs)."""
    if not task.deterministic:
        return 0, None
    anchor = state.get("anchor")
    anchor = stats.objective.item() if anchor is None else anchor
    if value - anchor > tolerance * abs(anchor):
        return 0, value
    return state.get("flat", 0) + 1, anchor


def stop(cfg, task, state: dict, stats, step, value, samples: int, held, iterations: int):
    """(reason or None, flat, anchor) after an iteration whose step was `step`, ending at U =
    value with `samples` drawn so far; held: the parameters held at this iteration."""
    last_held = task.frozen(iterations) if task.frozen else None
    stalled = task.deterministic and step.size == 0 and step.reason in STALLED
    flat, anchor = flatness(state, task, stats, value, cfg.patience_tolerance)
    impatient = cfg.patience is not None and flat >= cfg.patience
    if (stalled or impatient) and same(held, last_held):
        return (step.reason if stalled else "patience"), flat, anchor
    if cfg.samples_budget is not None and samples >= cfg.samples_budget:  # any run
        return "samples_budget", flat, anchor
    return None, flat, anchor
