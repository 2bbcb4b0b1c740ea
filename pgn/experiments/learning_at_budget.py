"""Whether a comparison's runs were still learning when their budget ran out
(pgn.experiments.compare): per run, the mean training return in the budget's fourth fifth and
from there to the run's end; per environment and method, their means over seeds and the rise
between them. A rise well above zero says the final returns are those of runs cut short, not of
methods at their plateau, so a longer budget could reorder them."""

from __future__ import annotations

import numpy as np

from pgn.core.standard_error import mean_and_stderr, plus_minus

WINDOWS = ((0.6, 0.8), (0.8, None))  # fractions of the budget; None: the run's last step


def late_returns(curve: list, budget: int) -> list[float] | None:
    """[mean return in (0.6 b, 0.8 b], mean return in (0.8 b, end]] of a run's learning curve
    [(steps, return)] (compare's curve.json: for pgn one point an iteration, its episodes'
    mean; for TRPO and PPO one a training episode), b = budget steps; None if a window holds no
    point."""
    if not curve:
        return None
    steps, returns = np.array(curve, dtype=float).T
    means = []
    for low, high in WINDOWS:
        inside = (steps > low * budget) & (steps <= (np.inf if high is None else high * budget))
        if not inside.any():
            return None
        means.append(float(returns[inside].mean()))
    return means


def late_table(results: list[dict]) -> list[str]:
    """The table of late_returns (rows' "late"), means over the seeds whose rows hold them, for
    every method of an environment where any row does."""
    envs = {r["env"] for r in results if r.get("late") is not None}
    groups = {}
    for r in results:
        if r["env"] in envs:
            late = groups.setdefault((r["env"], r["method"]), [])
            late += [r["late"]] if r.get("late") is not None else []
    if not groups:
        return []
    lines = ["", "Still learning at the budget? The mean training return (that of the training "
             "episodes, not the fresh ones of the final return) in the budget's fourth fifth and "
             "from there to the run's end, means over seeds, and the rise between them (mean ± "
             "s.e. over seeds); seeds 0 where no training episode ended in a window.", "",
             "| environment | method | seeds | 60-80% of the budget | 80% to the end "
             "| rise |", "|---|---|---|---|---|---|"]  # fmt: skip
    for (env_id, method), late in sorted(groups.items()):
        if not late:  # no training episode ended in a window
            lines.append(f"| {env_id} | {method} | 0 | - | - | - |")
            continue
        late = np.array(late)
        rise = plus_minus(*mean_and_stderr(late[:, 1] - late[:, 0]), "+.1f")
        lines.append(f"| {env_id} | {method} | {len(late)} | {late[:, 0].mean():.1f} "
                     f"| {late[:, 1].mean():.1f} | {rise} |")  # fmt: skip
    return lines
