"""Aggregate an arm sweep (supplement 6.7): each run's exact U normalised by the best value any
optimiser reached on that instance, against iteration and against seconds (median and
quartiles over instances), and a table of iterations and seconds to 99% of the best.

    python -m pgn.report_arm SWEEP_DIR OUT_PREFIX [--title T]
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np

from pgn.report import command_line, first_reach, groups, load_runs, publish


def normalise(runs: list[dict]) -> None:
    best = defaultdict(lambda: -np.inf)
    for run in runs:
        best[run["repetition"]] = max(best[run["repetition"]], np.nanmax(run["exact"]))
    for run in runs:
        run["ratio"] = run["exact"] / best[run["repetition"]]
        run["clock"] = np.cumsum(np.nan_to_num(run["seconds"]))


def table(runs: list[dict]) -> str:
    lines = [
        "| optimiser | instances | final U / best (median) | reached 99% | iterations to 99% "
        "(median) | seconds to 99% (median) | s / iteration |",
        "|---|---|---|---|---|---|---|",
    ]
    for (_, optimiser), group in groups(runs).items():
        hits = [first_reach(g["ratio"], 0.99) for g in group]
        reached = [(h, g["clock"][int(h)]) for h, g in zip(hits, group, strict=True) if h == h]
        iterations = f"{np.median([h for h, _ in reached]):.0f}" if reached else "never"
        seconds = f"{np.median([s for _, s in reached]):.2f}" if reached else "never"
        final = np.median([g["ratio"][-1] for g in group])
        per_iteration = np.mean([g["seconds"][1:].mean() for g in group])
        lines.append(
            f"| {optimiser} | {len(group)} | {final:.3f} | {len(reached)}/{len(group)} "
            f"| {iterations} | {seconds} | {per_iteration:.3f} |"
        )
    return "\n".join(lines) + "\n"


def figure(runs: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (by_iteration, by_time) = plt.subplots(1, 2, figsize=(12, 4.2))
    for (_, optimiser), group in groups(runs).items():
        length = min(len(g["ratio"]) for g in group)
        curves = np.stack([g["ratio"][:length] for g in group])
        low, mid, high = np.percentile(curves, [25, 50, 75], axis=0)
        (line,) = by_iteration.plot(np.arange(length), mid, label=optimiser)
        by_iteration.fill_between(np.arange(length), low, high, color=line.get_color(), alpha=0.15)
        clock = np.median(np.stack([g["clock"][:length] for g in group]), axis=0)
        by_time.plot(clock, mid, color=line.get_color(), label=optimiser)
        by_time.fill_between(clock, low, high, color=line.get_color(), alpha=0.15)
    for axis, label in ((by_iteration, "iteration"), (by_time, "seconds (median over instances)")):
        axis.set_xlabel(label)
        axis.set_ylabel("U / best U on the instance: median, quartiles")
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8)
    by_time.set_xscale("symlog", linthresh=0.1)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def report(sweep: Path, prefix: Path, title: str) -> str:
    runs = [r for r in load_runs(sweep) if r["summary"] is not None]
    if not runs:
        raise SystemExit(f"pgn.report_arm: no finished runs under {sweep}")
    normalise(runs)
    return publish(prefix, title, lambda path: figure(runs, path, title), table(runs))


if __name__ == "__main__":
    command_line(report, __doc__, "N-link arm")
