"""Choosing the trust region's radius for `make compare` on seeds it does not use (issue 23,
item 4): step.max_kl, the mean per-state KL a step may move the policy by, shared by the three
directions so that they differ only in where they point.

    python -m pgn.experiments.max_kl [--out runs/max-kl] [--jobs 2] [--publish docs/results]

Each candidate in CANDIDATES runs every pgn direction of make compare (pgn.experiments.compare
.DEFAULT) on every environment of its small scale, on SEEDS (seeds.master; the comparison uses
0-9), for BUDGET steps, scored as the comparison scores (the mean undiscounted return of 32
fresh episodes). Per (environment, direction), the candidates are ranked by their mean score
over SEEDS (1 the best, ties sharing their mean rank); the chosen radius has the lowest mean rank
over the pairs, a tie going to the one nearest TRPO's default 0.01 in log scale. The rule was
fixed before the runs (docs/preregistration/gymnasium.yaml).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from scipy.stats import rankdata

from pgn.experiments import compare
from pgn.experiments.runs import copy_out

CANDIDATES = (0.003, 0.01, 0.03)
SEEDS = (1000, 1001)
BUDGET = 50_000
DIRECTIONS = [m for m in compare.DEFAULT if m not in compare.PEERS]


def label(direction: str, max_kl: float) -> str:
    """The comparison's name of a direction run at step.max_kl = max_kl."""
    return f"{direction}{compare.VARIANT}{max_kl!r}"


def choose(results: list[dict]) -> tuple[float, dict, dict]:
    """(chosen max_kl, {(env, direction): ranks (len(CANDIDATES),)}, {(env, direction): mean
    scores}) from the tuning runs' rows (the module docstring's rule)."""
    ranks, scores = {}, {}
    for env_id in sorted({r["env"] for r in results}):
        for direction in DIRECTIONS:
            means = []
            for value in CANDIDATES:
                name = label(direction, value)
                own = [r["return"] for r in results if r["env"] == env_id and r["method"] == name]
                if len(own) != len(SEEDS):
                    raise ValueError(
                        f"max_kl: {env_id} {label(direction, value)} has {len(own)} runs, "
                        f"not {len(SEEDS)}"
                    )
                means.append(float(np.mean(own)))
            scores[(env_id, direction)] = np.array(means)
            ranks[(env_id, direction)] = rankdata(-np.array(means))
    mean_rank = np.mean(list(ranks.values()), axis=0)
    best = np.flatnonzero(mean_rank == mean_rank.min())
    chosen = min((CANDIDATES[i] for i in best), key=lambda v: abs(math.log(v / 0.01)))
    return chosen, ranks, scores


def report(results: list[dict]) -> str:
    """The tuning's table: per (environment, direction) each candidate's mean score and rank,
    then the mean ranks and the choice."""
    chosen, ranks, scores = choose(results)
    head = " | ".join(f"max_kl {v}" for v in CANDIDATES)
    lines = [
        f"Seeds {list(SEEDS)}, {BUDGET:,} environment steps a run; score = mean undiscounted "
        "return of 32 fresh episodes (mean over the seeds), rank 1 the best.",
        "",
        f"| environment | direction | {head} |",
        "|---|---|" + "---|" * len(CANDIDATES),
    ]
    for (env_id, direction), rank in ranks.items():
        cells = " | ".join(
            f"{s:.1f} ({r:g})" for s, r in zip(scores[(env_id, direction)], rank, strict=True)
        )
        lines.append(f"| {env_id} | {direction} | {cells} |")
    mean_rank = np.mean(list(ranks.values()), axis=0)
    cells = " | ".join(f"{r:.2f}" for r in mean_rank)
    lines += [f"| mean rank | | {cells} |", "", f"Chosen: **max_kl = {chosen}**."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("runs/max-kl"))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--publish", type=Path, help="also copy gymnasium_max_kl.md here")
    args = parser.parse_args(argv)
    methods = [label(d, v) for d in DIRECTIONS for v in CANDIDATES]
    envs = compare.SCALES["small"][0][0]
    results = compare.run(envs, SEEDS, BUDGET, methods, 32, args.out, args.jobs)
    text = "# Choosing max_kl for make compare\n\n" + report(results)
    (args.out / "gymnasium_max_kl.md").write_text(text)
    copy_out([args.out / "gymnasium_max_kl.md"], args.publish)
    print(text)


if __name__ == "__main__":
    main()
