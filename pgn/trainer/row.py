"""A history row: what one iteration of a run records in history.jsonl (and TensorBoard).

Keys: objective/* (the estimate, its standard error, the exact value where known, the score
after the step), step/* (size, evaluations, reason and the rule's info), direction/* (norm,
slope and the direction's diagnostics), gradient/norm, estimator/*, time/*, samples/total.
history=compact keeps only COMPACT, for runs of 10,000 iterations by the hundred.
"""

from __future__ import annotations

import math

# a compact history row (history=compact) keeps only these
COMPACT = (
    "iteration",
    "objective/exact",
    "objective/estimate",
    "objective/after_step",
    "step/size",
    "step/evaluations",
    "step/reason",
    "time/iteration",
    "samples/total",
    "stopped",
)


def is_finite(value) -> bool:
    return not isinstance(value, float) or math.isfinite(value)


def record(stats, direction, step, exact_value, times, samples) -> dict:
    diagnostics = {
        f"direction/{k}": float(v)
        for k, v in direction.diagnostics.items()
        if isinstance(v, int | float | bool)
    }
    return {
        "objective/estimate": stats.objective.item(),
        "objective/estimate_stderr": stats.stderr.objective.item() if stats.stderr else None,
        "objective/exact": exact_value,
        "objective/after_step": step.objective,
        "step/size": step.size,
        "step/evaluations": step.evaluations,
        "step/reason": step.reason,
        **{f"step/{k}": float(v) for k, v in step.info.items()},
        "direction/norm": direction.vector.norm().item(),
        "direction/slope": direction.slope,
        "gradient/norm": stats.gradient.norm().item(),
        **diagnostics,
        **{f"estimator/{k}": float(v) for k, v in stats.info.items()},
        **{f"time/{k}": v for k, v in times.items()},
        "samples/total": samples,
    }
