"""Aggregate the arm experiment (supplement 6.7): the per-optimiser tuning of the line search, and
the evaluation of every optimiser under each noise protocol.

    python -m pgn.experiments.arm SWEEP_DIR OUT_PREFIX [--tuning TUNING_SWEEP_DIR] [--title T]

Normalisation (the paper's): a run's exact U divided by the best U that any optimiser reached on
that instance under the same noise protocol (each protocol is its own problem: with sigma fixed
the optimum is lower). A run that stopped early (its line search could no longer move w, or,
under `patience`, U had not risen for that many iterations in a row) keeps its last value. Per
noise protocol: the median and quartiles against iteration and against seconds; per optimiser
the instances that reach 99% of the best and the median iterations and seconds they took. The
paired comparisons are the claims report's (pgn.experiments.claim_rows: censored iterations to
99%, one Holm family per protocol, as docs/preregistration/claims.yaml fixes them), read from
`records`.

Tuning (`choose`): per optimiser, the (method, first trial) pair whose tuning runs reach 99% of
their instance's best on the most tuning instances, then with the fewest objective evaluations
(estimates and line-search trials) to get there (median), then with the highest mean normalised
final U, then with the fewest evaluations in all (so that, where every pair leaves U where it
was, the cheapest is kept). Evaluations, not seconds: the choice is the same on every run and
machine, as the runs' numbers are.
"""

from __future__ import annotations

import argparse
import math
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from pgn.experiments.runs import OPTIMISERS, load_runs, publish, save, stopped
from pgn.tasks.arm import NOISE_PROTOCOLS

TARGET = 0.99


def arm_runs(sweep: Path) -> list[dict]:
    """The finished runs under `sweep`, each normalised by its instance's best U, with its
    protocol, line search, and the iteration and seconds at which it first reached TARGET."""
    runs = [r for r in load_runs(sweep) if r["summary"] is not None]
    best = defaultdict(lambda: -np.inf)
    for run in runs:
        run["noise"] = run["config"]["env"]["noise"]
        key = (run["repetition"], run["noise"])
        best[key] = max(best[key], np.nanmax(run["exact"]))
    length = max((r["iterations"] + 1 for r in runs), default=0)
    for run in runs:
        step = run["config"]["step"]
        run["search"] = (
            f"{step['method']}, {step['initialisation']}"
            if run["step"] == "line_search"
            else run["step"]
        )
        ratio = run["exact"] / best[(run["repetition"], run["noise"])]
        clock = np.cumsum(np.nan_to_num(run["seconds"]))
        evaluations = np.cumsum(run["evaluations"])
        pad = length - len(ratio)  # a stopped run keeps its last value
        run["ratio"] = np.concatenate([ratio, np.full(pad, ratio[-1])])
        run["clock"] = np.concatenate([clock, np.full(pad, clock[-1])])
        hits = np.nonzero(ratio >= TARGET)[0]
        run["reach_iteration"] = float(hits[0]) if hits.size else np.inf
        run["reach_seconds"] = float(clock[hits[0]]) if hits.size else np.inf
        run["reach_evaluations"] = float(evaluations[hits[0]]) if hits.size else np.inf
        run["total_evaluations"] = float(evaluations[-1])
        run["stopped"] = run["summary"].get("stopped")
    return runs


def records(runs: list[dict]) -> list[dict]:
    """arm_runs' runs as what the reports and the claims read of them (pgn.experiments.run_data):
    the line search, the budget in iterations, the iteration, seconds and objective evaluations at
    which each reached TARGET (None if it never did), its totals, its final U / best, and why and
    when it stopped early."""
    never = lambda x: None if math.isinf(x) else x  # noqa: E731
    step = lambda r, key: r["config"]["step"].get(key)  # noqa: E731
    return [
        {
            "optimiser": r["optimiser"],
            "noise": r["noise"],
            "search": r["search"],
            "method": step(r, "method"),
            "initialisation": step(r, "initialisation"),
            "repetition": r["repetition"],
            "master": r["config"]["seeds"]["master"],
            "budget": r["iterations"],
            "reach_iteration": never(r["reach_iteration"]),
            "reach_seconds": never(r["reach_seconds"]),
            "reach_evaluations": never(r["reach_evaluations"]),
            "seconds": float(r["clock"][-1]),
            "seconds_per_iteration": float(r["seconds"][1:].mean()),
            "total_evaluations": r["total_evaluations"],
            "final_ratio": float(r["ratio"][-1]),
            **stopped(r["summary"]),
        }
        for r in runs
    ]


def _by(runs, *keys) -> dict:
    grouped = defaultdict(list)
    for run in runs:
        grouped[tuple(run[k] for k in keys)].append(run)
    return grouped


def _median(values, fmt: str = ".0f") -> str:
    finite = [v for v in values if np.isfinite(v)]
    return f"{np.median(finite):{fmt}}" if finite else "never"


def _inf(value: float | None) -> float:
    return np.inf if value is None else value


def choose(tuning: list[dict]) -> dict[str, dict]:
    """The tuning runs' records -> {optimiser: {"method", "initialisation", "search", "reached",
    "evaluations", "final", "all"}}."""
    choices = {}
    for (optimiser,), group in _by(tuning, "optimiser").items():
        scored = []
        for (search,), runs in _by(group, "search").items():
            evaluations = [_inf(r["reach_evaluations"]) for r in runs]
            reached = sum(np.isfinite(e) for e in evaluations)
            final = float(np.mean([r["final_ratio"] for r in runs]))
            median = float(np.median(evaluations))
            cost = float(np.sum([r["total_evaluations"] for r in runs]))
            key = (-reached, median, -final, cost, search)
            scored.append((key, search, runs[0], reached, median, final, runs))
        scored.sort(key=lambda s: s[0])
        _, search, first, reached, median, final, runs = scored[0]
        choices[optimiser] = {
            "method": first["method"],
            "initialisation": first["initialisation"],
            "search": search,
            "reached": f"{reached}/{len(runs)}",
            "evaluations": median,
            "final": final,
            "all": [(s[1], s[3], len(s[6]), s[4], s[5]) for s in scored],
        }
    return choices


def tuning_table(choices: dict[str, dict]) -> str:
    lines = [
        "| optimiser | line search, first trial | reached 99% (tuning instances) "
        "| median evaluations to 99% | mean final U / best | chosen |",
        "|---|---|---|---|---|---|",
    ]
    for optimiser in (o for o in OPTIMISERS if o in choices):
        for search, reached, n, evaluations, final in choices[optimiser]["all"]:
            chosen = "**yes**" if search == choices[optimiser]["search"] else ""
            shown = f"{evaluations:.0f}" if np.isfinite(evaluations) else "never"
            lines.append(
                f"| {optimiser} | {search} | {reached}/{n} | {shown} | {final:.3g} | {chosen} |"
            )
    return "\n".join(lines) + "\n"


def table(runs: list[dict]) -> str:
    """The evaluation table of the runs' records."""
    lines = [
        "| noise | optimiser | line search | instances | final U / best (median) "
        "| reached 99% | iterations to 99% (median) | seconds to 99% (median) "
        "| s / iteration | stopped early (of the instances) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    grouped = _by(runs, "noise", "optimiser")
    for noise in NOISE_PROTOCOLS:
        for optimiser in OPTIMISERS:
            group = grouped.get((noise, optimiser))
            if not group:
                continue
            reached = sum(g["reach_iteration"] is not None for g in group)
            per_iteration = np.mean([g["seconds_per_iteration"] for g in group])
            reasons = Counter(g["stopped"] for g in group if g["stopped"])
            early = ", ".join(f"{n} {why}" for why, n in sorted(reasons.items())) or "0"
            lines.append(
                f"| {noise} | {optimiser} | {group[0]['search']} | {len(group)} "
                f"| {np.median([g['final_ratio'] for g in group]):.3g} | {reached}/{len(group)} "
                f"| {_median(_inf(g['reach_iteration']) for g in group)} "
                f"| {_median((_inf(g['reach_seconds']) for g in group), '.3g')} "
                f"| {per_iteration:.3f} | {early} |"
            )
    return "\n".join(lines) + "\n"


def figure(runs: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    protocols = [n for n in NOISE_PROTOCOLS if any(r["noise"] == n for r in runs)]
    fig, axes = plt.subplots(2, len(protocols), figsize=(5.5 * len(protocols), 8), squeeze=False)
    colours = {o: f"C{i}" for i, o in enumerate(OPTIMISERS)}
    grouped = _by(runs, "noise", "optimiser")
    for column, noise in enumerate(protocols):
        for optimiser in OPTIMISERS:
            group = grouped.get((noise, optimiser))
            if not group:
                continue
            curves = np.stack([g["ratio"] for g in group])
            low, mid, high = np.percentile(curves, [25, 50, 75], axis=0)
            clock = np.median(np.stack([g["clock"] for g in group]), axis=0)
            for axis, x in ((axes[0, column], np.arange(len(mid))), (axes[1, column], clock)):
                axis.plot(x, mid, color=colours[optimiser], label=optimiser)
                axis.fill_between(x, low, high, color=colours[optimiser], alpha=0.15)
        axes[0, column].set_title(f"noise: {noise}")
        axes[0, column].set_xlabel("iteration")
        axes[1, column].set_xlabel("seconds (median over instances)")
        axes[1, column].set_xscale("symlog", linthresh=1.0)
        for axis in axes[:, column]:
            axis.set_ylabel("U / best U on the instance: median, quartiles")
            axis.grid(alpha=0.3)
            axis.legend(fontsize=7)
    save(fig, path, title, dpi=110)


def text(evaluated: list[dict], tuning: list[dict] | None = None) -> str:
    """The report's Markdown after its title, from the records alone (`records`)."""
    out = ""
    if tuning:
        out += "## Tuning: each optimiser's line search\n\n" + tuning_table(choose(tuning)) + "\n"
    return out + (
        "## Evaluation\n\n"
        + table(evaluated)
        + "\nThe paired comparisons (censored iterations to 99%, the pre-registered families "
        "arm_fixed, arm_learned and arm_two_phase) are in the claims report.\n"
    )


def report(sweep: Path, prefix: Path, title: str, tuning: Path | None = None) -> str:
    runs = arm_runs(sweep)
    if not runs:
        raise SystemExit(f"pgn.experiments.arm: no finished runs under {sweep}")
    tuned = records(arm_runs(tuning)) if tuning is not None else None
    return publish(
        prefix, title, lambda path: figure(runs, path, title), text(records(runs), tuned)
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep", type=Path)
    parser.add_argument("prefix", type=Path)
    parser.add_argument("--tuning", type=Path, default=None)
    parser.add_argument("--title", default="N-link arm")
    args = parser.parse_args()
    print(report(args.sweep, args.prefix, args.title, args.tuning))


if __name__ == "__main__":
    main()
