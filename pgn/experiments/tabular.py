"""The random tabular MDPs' report: a sweep's runs as progress curves and a Markdown table.

    python -m pgn.experiments.tabular SWEEP_DIR OUT_PREFIX [--title T]

reads every <run>/history.jsonl with its config.yaml under SWEEP_DIR, and writes OUT_PREFIX.png
and OUT_PREFIX.md. Runs are grouped by (estimator, optimiser) and paired by repetition (the
problem instance). Each curve is normalised per instance as progress = (U_k - U_0) / (U_best -
U_0), U_best the best exact objective any optimiser reached on that instance, so that instances
of different scale average meaningfully: 0 is the start, 1 the best found.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np

from pgn.experiments.runs import OPTIMISERS, command_line, load_runs, publish, save, stopped


def normalise_progress(runs: list[dict]) -> None:
    best = defaultdict(lambda: -np.inf)
    for run in runs:
        key = (run["estimator"], run["repetition"])
        best[key] = max(best[key], np.nanmax(run["exact"]))
    for run in runs:
        top, start = best[(run["estimator"], run["repetition"])], run["exact"][0]
        run["progress"] = (
            (run["exact"] - start) / (top - start) if top > start else 0 * run["exact"]
        )


def first_reach(progress: np.ndarray, level: float) -> float | None:
    hits = np.nonzero(progress >= level)[0]
    return float(hits[0]) if hits.size else None


def finished(sweep: Path) -> list[dict]:
    """The finished runs under `sweep`, their progress normalised per instance."""
    runs = [r for r in load_runs(sweep) if r["summary"] is not None]
    normalise_progress(runs)
    return runs


def records(runs: list[dict]) -> list[dict]:
    """What the report and the claims read of each run of `finished` (pgn.experiments.run_data):
    its final exact U (objective) and progress, the first iterations at which its progress
    reached 0.95 and 0.99 (None: never), its seconds per iteration and safeguarded iterations."""
    return [
        {
            "optimiser": r["optimiser"],
            "estimator": r["estimator"],
            "repetition": r["repetition"],
            "master": r["config"]["seeds"]["master"],
            "objective": float(r["exact"][-1]),
            "progress": float(r["progress"][-1]),
            "reach95": first_reach(r["progress"], 0.95),
            "reach99": first_reach(r["progress"], 0.99),
            "seconds_per_iteration": float(r["seconds"][1:].mean()),
            "safeguarded": float(r["safeguarded"]),
            "iterations": len(r["exact"]) - 1,
            **stopped(r["summary"]),
        }
        for r in runs
    ]


def _reach(group: list[dict], key: str) -> str:
    """'k/n, median m': how many instances reached the level (key: reach95, reach99), and the
    median first iteration at which those did."""
    reached = [g[key] for g in group if g[key] is not None]
    median = f", median {np.median(reached):.0f}" if reached else ""
    return f"{len(reached)}/{len(group)}{median}"


def groups(runs):
    grouped = defaultdict(list)
    for run in runs:
        grouped[(run["estimator"], run["optimiser"])].append(run)
    order = {name: i for i, name in enumerate(OPTIMISERS)}
    return dict(sorted(grouped.items(), key=lambda kv: (kv[0][0], order.get(kv[0][1], 99))))


def table(runs: list[dict]) -> str:
    """The report's table of the runs' records."""
    lines = [
        "| estimator | optimiser | final progress (mean ± sd) | final U (mean) "
        "| reached 95%: instances, iteration | reached 99% | s / iteration "
        "| safeguarded iterations (mean) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (estimator, optimiser), group in groups(runs).items():
        final = np.array([g["progress"] for g in group])
        u = np.array([g["objective"] for g in group])
        seconds = np.mean([g["seconds_per_iteration"] for g in group])
        guarded = np.mean([g["safeguarded"] for g in group])
        lines.append(
            f"| {estimator} | {optimiser} | {final.mean():.3f} ± {final.std():.3f} "
            f"| {u.mean():.4f} | {_reach(group, 'reach95')} | {_reach(group, 'reach99')} "
            f"| {seconds:.4f} | {guarded:.1f} |"
        )
    return "\n".join(lines) + "\n"


def figure(runs: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    estimators = sorted({r["estimator"] for r in runs})
    fig, axes = plt.subplots(1, len(estimators), figsize=(6 * len(estimators), 4.2), squeeze=False)
    for axis, estimator in zip(axes[0], estimators, strict=True):
        for (est, optimiser), group in groups(runs).items():
            if est != estimator:
                continue
            length = min(len(g["progress"]) for g in group)
            curves = np.stack([g["progress"][:length] for g in group])
            mean, low, high = curves.mean(0), *np.percentile(curves, [25, 75], axis=0)
            steps = np.arange(length)
            (line,) = axis.plot(steps, mean, label=optimiser)
            axis.fill_between(steps, low, high, color=line.get_color(), alpha=0.15)
        axis.set_title(f"{estimator} statistics")
        axis.set_xlabel("iteration")
        axis.set_ylabel("(U - U0) / (U_best - U0): mean, interquartile band")
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8)
    save(fig, path, title)


def report(sweep: Path, prefix: Path, title: str) -> str:
    runs = load_runs(sweep)
    if not runs:
        raise SystemExit(f"pgn.experiments.tabular: no runs (history.jsonl) under {sweep}")
    incomplete = [r for r in runs if not r["complete"]]
    if incomplete:
        raise SystemExit(
            f"pgn.experiments.tabular: {len(incomplete)} runs under {sweep} are unfinished"
        )
    normalise_progress(runs)
    return publish(prefix, title, lambda path: figure(runs, path, title), table(records(runs)))


if __name__ == "__main__":
    command_line(report, __doc__, "pgn")
