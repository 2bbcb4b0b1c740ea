"""Aggregate a Tetris sweep: mean lines per game against iteration, and a table beside
published scores with the same (Bertsekas-Tsitsiklis) features on 10 x 20.

    python -m pgn.experiments.tetris SWEEP_DIR OUT_PREFIX [--title T]

The curve at iteration k is the mean lines per game of the direction games played at w_k (the
estimate Algorithm 1 made there); the final point is the final policy on fresh games (the
evaluation seed stream, never a training seed). Mean and standard error over repetitions.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from pgn.core.standard_error import mean_and_stderr
from pgn.experiments.runs import OPTIMISERS, command_line, publish, save, stopped

PUBLISHED = (
    ("lambda-policy iteration (Scherrer 2013, Bertsekas-Ioffe protocol)", "about 4,000"),
    ("natural policy gradient (Kakade 2002, as tabulated by Szita & Lorincz 2006)", "about 6,800"),
)


def load(sweep: Path) -> dict[str, list[dict]]:
    runs = defaultdict(list)
    for path in sorted(sweep.rglob("summary.json")):
        config = OmegaConf.to_container(OmegaConf.load(path.parent / "config.yaml"))
        rows = [json.loads(x) for x in (path.parent / "history.jsonl").read_text().splitlines()]
        summary = json.loads(path.read_text())
        curve = [r["objective/estimate"] for r in rows[1:]] + [summary["objective"]]
        runs[config["optimiser"]["name"]].append(
            {
                "repetition": config["seeds"]["repetition"],
                "master": config["seeds"]["master"],
                "curve": np.array(curve, dtype=float),
                "summary": summary,
                "seconds": np.array([r["time/iteration"] for r in rows[1:]]),
                "placements": np.array([r["samples/total"] for r in rows[1:]], dtype=float),
            }
        )
    order = {name: i for i, name in enumerate(OPTIMISERS)}
    return dict(sorted(runs.items(), key=lambda kv: order.get(kv[0], 99)))


def records(runs: dict[str, list[dict]]) -> list[dict]:
    """What the report and the claims read of each run of `load` (pgn.experiments.run_data): its
    final policy's Gibbs lines per game on fresh games (objective) and greedy ones, its best
    iteration's, its seconds and placements per iteration."""
    return [
        {
            "optimiser": name,
            "repetition": g["repetition"],
            "master": g["master"],
            "objective": float(g["summary"]["objective"]),
            "gibbs": float(g["summary"]["evaluation"]["gibbs_lines_per_game"]),
            "greedy": float(g["summary"]["evaluation"]["greedy_lines_per_game"]),
            "best": float(g["curve"].max()),
            "seconds_per_iteration": float(g["seconds"].mean()),
            "placements_per_iteration": float(np.diff(g["placements"], prepend=0).mean()),
            "iterations": len(g["seconds"]),
            **stopped(g["summary"]),
        }
        for name, group in runs.items()
        for g in group
    ]


def table(records: list[dict]) -> str:
    """The report's table of the runs' records, in the canonical optimiser order."""
    lines = [
        "| optimiser | repetitions | final Gibbs lines/game (fresh games) "
        "| final greedy lines/game | best iteration's lines/game | s / iteration "
        "| placements / iteration |",
        "|---|---|---|---|---|---|---|",
    ]
    grouped = defaultdict(list)
    for r in records:
        grouped[r["optimiser"]].append(r)
    order = {name: i for i, name in enumerate(OPTIMISERS)}
    for name, group in sorted(grouped.items(), key=lambda kv: order.get(kv[0], 99)):
        gibbs = mean_and_stderr([g["gibbs"] for g in group])
        greedy = mean_and_stderr([g["greedy"] for g in group])
        best = mean_and_stderr([g["best"] for g in group])
        seconds = np.mean([g["seconds_per_iteration"] for g in group])
        placements = np.mean([g["placements_per_iteration"] for g in group])
        lines.append(
            f"| {name} | {len(group)} | {gibbs[0]:.1f} ± {gibbs[1]:.1f} | {greedy[0]:.1f} ± "
            f"{greedy[1]:.1f} | {best[0]:.1f} ± {best[1]:.1f} | {seconds:.2f} | {placements:,.0f} |"
        )
    lines += [
        "",
        "Published scores with Bertsekas-Tsitsiklis features on 10 x 20 (lines per game):",
        "",
    ]
    lines += [f"- {method}: {score}" for method, score in PUBLISHED]
    return "\n".join(lines) + "\n"


def figure(runs: dict[str, list[dict]], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axis = plt.subplots(figsize=(7, 4.2))
    for name, group in runs.items():
        length = min(len(g["curve"]) for g in group)
        curves = np.stack([g["curve"][:length] for g in group])
        mean, se = mean_and_stderr(curves, single=0.0)
        steps = np.arange(length)
        (line,) = axis.plot(steps, mean, label=name)
        axis.fill_between(steps, mean - se, mean + se, color=line.get_color(), alpha=0.2)
    axis.set_xlabel("iteration")
    axis.set_ylabel("lines per game (mean ± s.e. over repetitions)")
    axis.set_title(title)
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    save(fig, path)


def report(sweep: Path, prefix: Path, title: str) -> str:
    runs = load(sweep)
    if not runs:
        raise SystemExit(f"pgn.experiments.tetris: no finished runs (summary.json) under {sweep}")
    return publish(prefix, title, lambda path: figure(runs, path, title), table(records(runs)))


if __name__ == "__main__":
    command_line(report, __doc__, "Tetris")
