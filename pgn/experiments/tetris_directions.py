"""Which direction is better, at fixed Tetris policies (issue 8, item 2: `tetris_directions`).

    python -m pgn.experiments.tetris_directions [--policies 24] [--direction-games 1000]
        [--scoring-games 500] [--threads 2] [--trajectories runs/reproduce/sweeps/small/tetris]
        [--out runs/tetris_directions] [--publish DIR]

Training runs confound a direction with the path it took; this study holds the policy fixed.

1. Trajectories: the runs of `make reproduce`'s Tetris sweep (tetris_small: 6 optimisers x 3
   repetitions x 12 iterations; `--trajectories`, run there first if it holds no runs), whose
   histories give a policy per iteration with the lines per game of its direction games, and
   whose summaries give the final policy with its lines on fresh games.
2. Policies: `--policies` of them, each the unused one nearest in log(1 + lines per game) to
   targets spaced evenly in it between the fewest and the most lines found.
3. At each policy w, two independent batches of `--direction-games` games of Algorithm 1: every
   direction of pgn.directions.agreement.COMPARED from batch 1, and from batch 2; the direction
   noise is the angle between the two. On batch 1 also the angles between the directions and
   -H2 against the best multiple of the Fisher (agreement's residual).
4. Scoring on common random numbers: 2 x `--scoring-games` fresh Gibbs games, the same games for
   w and for every w + alpha d / |d| (alpha in STEPS, d each direction from batch 1). alpha* is
   the best mean on the first half (the choice); the held-out gain is
   log((1 + L(alpha*)) / (1 + L(w))), L the mean lines per game on the second half (the 1 keeps
   a policy that clears no lines finite).
5. Comparison: approximate Newton's held-out gain against each other direction's, paired on
   policies (pgn.experiments.paired: sign test, Wilcoxon, Holm; its verdict rule), and the median
   gain with its distribution-free 95% interval per direction.

Each policy's measurements are written to policies/<index>.json as they finish, so a killed
study resumes. Seeds: every batch's games come from SeedSequence([MASTER, policy index, batch]).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import torch

from pgn.directions.agreement import COMPARED, agreement, angle
from pgn.envs.tetris.games import game_seeds, play
from pgn.estimators.tetris_recurrent import games_statistics
from pgn.estimators.tetris_traces import play_traced
from pgn.experiments.jobs import run_sweep
from pgn.experiments.paired import family, median_interval
from pgn.experiments.runs import copy_out, load_runs, save
from pgn.experiments.sweeps import SCALES, tetris_sweeps

MASTER = 20121203  # the study's seed: every game below comes from it
STEPS = (0.5, 2.0, 8.0, 32.0, 128.0)  # unit steps scored (issue 8's shorter set)
REFERENCE = "approximate_newton"


def trajectories(directory: Path) -> Path:
    """The sweep whose runs' policies the study measures: make reproduce's Tetris sweep, run
    (or resumed) into `directory` unless it already holds finished runs."""
    if not any(directory.rglob("summary.json")):
        if directory.name != "tetris":
            raise SystemExit(f"tetris_directions: no finished runs in {directory}")
        for overrides in tetris_sweeps(SCALES["small"], directory.parent):
            run_sweep(overrides)
    return directory


def pick_policies(sweep: Path, count: int) -> list[dict]:
    """`count` policies of the sweep's runs spread evenly in log(1 + lines per game): {params,
    lines (of the direction games at that policy), source (run path, iteration)}."""
    found = []
    for run in load_runs(sweep):
        # row k's estimate was made at the policy of row k - 1, before iteration k's step
        for k, (params, lines) in enumerate(zip(run["params"], run["estimate"][1:], strict=False)):
            if params is not None and np.isfinite(lines):
                found.append({"params": params, "lines": float(lines), "source": [run["path"], k]})
        summary = run["summary"]
        if summary is not None and "params" in summary:  # the final policy, on fresh games
            found.append({"params": summary["params"], "lines": float(summary["objective"]),
                          "source": [run["path"], summary["iterations"]]})  # fmt: skip
    if len(found) < count:
        raise SystemExit(f"tetris_directions: {len(found)} policies found, {count} asked for")
    logs = np.log1p([f["lines"] for f in found])
    chosen = []
    for target in np.linspace(logs.min(), logs.max(), count):
        order = np.argsort(np.abs(logs - target))
        chosen.append(next(int(i) for i in order if int(i) not in chosen))
    return [found[i] for i in sorted(chosen, key=lambda i: logs[i])]


def directions_of(stats) -> dict[str, torch.Tensor]:
    return {name: make(stats).vector for name, make in COMPARED.items()}


def measure(policy: dict, index: int, direction_games: int, scoring_games: int, threads: int):
    """Step 3 and 4 of the module docstring at one policy: a JSON-able record."""
    w = np.asarray(policy["params"], dtype=np.float64)
    seeds = [int(np.random.SeedSequence([MASTER, index, b]).generate_state(1)[0]) for b in range(3)]
    batches = [
        games_statistics(play_traced(w, game_seeds(s, direction_games), threads=threads))
        for s in seeds[:2]
    ]
    first, second = (directions_of(stats) for stats in batches)
    scoring = game_seeds(seeds[2], 2 * scoring_games)
    halves = lambda lines: (lines[:scoring_games].mean(), lines[scoring_games:].mean())  # noqa: E731
    start = halves(play(w, scoring, mode="gibbs", threads=threads).lines.astype(float))
    record = {
        "index": index,
        "source": policy["source"],
        "lines": float(batches[0].objective),
        "start": [float(v) for v in start],
        "agreement": agreement(batches[0]),
        "ess_h2": batches[0].info["ess_h2"],
        "ess_fisher": batches[0].info["ess_fisher"],
        "noise": {name: angle(first[name], second[name]) for name in first},
        "scores": {},
        "chosen": {},
        "gain": {},
    }
    for name, d in first.items():
        unit = (d / d.norm()).numpy() if d.norm() > 0 else d.numpy()
        scores = [
            halves(play(w + a * unit, scoring, mode="gibbs", threads=threads).lines.astype(float))
            for a in STEPS
        ]
        best = int(np.argmax([choice for choice, _ in scores]))
        record["scores"][name] = [[float(c), float(h)] for c, h in scores]
        record["chosen"][name] = STEPS[best]
        record["gain"][name] = math.log((1 + scores[best][1]) / (1 + start[1]))
    return record


def comparisons(records: list[dict]) -> list[str]:
    """Markdown rows: approximate Newton's held-out gain against each other direction's."""
    ours = np.array([r["gain"][REFERENCE] for r in records])
    pairs = [
        (n, ours, np.array([r["gain"][n] for r in records])) for n in COMPARED if n != REFERENCE
    ]
    return [
        f"| {REFERENCE} - {c.name} | {len(c.differences)} | {c.interval.median:+.3f} "
        f"[{c.interval.low:+.3f}, {c.interval.high:+.3f}] | {c.sign.wins}-{c.sign.losses} "
        f"| {c.sign.p:.3g} | {c.wilcoxon_p:.3g} | {c.holm_p:.3g} | {c.verdict} |"
        for c in family(pairs)
    ]


def report(records: list[dict], settings: str) -> str:
    lines_at = np.array([r["lines"] for r in records])
    out = [
        "# Tetris: the directions at fixed policies (tetris_directions)",
        "",
        settings,
        "",
        f"{len(records)} policies from {lines_at.min():.1f} to {lines_at.max():,.0f} lines per "
        "game (their first direction batch). Held-out gain = log((1 + lines at alpha*) / "
        "(1 + lines at w)) on the scoring games' second half, alpha* chosen on the first; "
        "noise = the angle between the directions of two independent batches.",
        "",
        "| direction | median held-out gain [95% interval] | mean gain | policies with gain > 0 "
        "| median noise (degrees) | alpha* at the set's top |",
        "|---|---|---|---|---|---|",
    ]
    for name in COMPARED:
        gains = np.array([r["gain"][name] for r in records])
        interval = median_interval(gains)
        noise = np.nanmedian([r["noise"][name] for r in records])
        top = sum(r["chosen"][name] == STEPS[-1] for r in records)
        out.append(
            f"| {name} | {interval.median:+.3f} [{interval.low:+.3f}, {interval.high:+.3f}] "
            f"| {gains.mean():+.3f} | {(gains > 0).sum()}/{len(gains)} | {noise:.1f} "
            f"| {top}/{len(records)} |"
        )
    out += [
        "",
        "Paired on policies (pgn.experiments.paired; verdict on 'approximate Newton's held-out "
        "gain is "
        "larger'):",
        "",
        "| paired difference of gain | policies | median [95% interval] | wins-losses "
        "| sign test p | Wilcoxon p | Holm p (sign) | verdict |",
        "|---|---|---|---|---|---|---|---|",
        *comparisons(records),
        "",
        "Per policy (lines per game; gains; angle between approximate Newton and natural "
        "gradient on the same games; ||(-H2)/c - G|| / ||G||):",
        "",
        "| policy | lines/game | " + " | ".join(f"gain {n}" for n in COMPARED)
        + " | angle AN-natural | -H2 vs Fisher residual | ESS H2 / Fisher |",
        "|---" * (5 + len(COMPARED)) + "|",
    ]  # fmt: skip
    for r in records:
        gains = " | ".join(f"{r['gain'][n]:+.3f}" for n in COMPARED)
        a = r["agreement"]
        out.append(
            f"| {r['index']} | {r['lines']:,.1f} | {gains} "
            f"| {a['angle/natural-approximate_newton']:.1f} | {a['h2_fisher_residual']:.3f} "
            f"| {r['ess_h2']:.0f} / {r['ess_fisher']:.0f} |"
        )
    return "\n".join(out) + "\n"


def figure(records: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lines_at = np.array([r["lines"] for r in records])
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for name in COMPARED:
        axes[0].plot(lines_at, [r["gain"][name] for r in records], "o-", label=name, ms=3)
        axes[1].plot(lines_at, [r["noise"][name] for r in records], "o-", label=name, ms=3)
    axes[2].plot(lines_at, [r["agreement"]["angle/natural-approximate_newton"] for r in records],
                 "o-", label="angle AN-natural (degrees)", ms=3)  # fmt: skip
    twin = axes[2].twinx()
    twin.plot(lines_at, [r["agreement"]["h2_fisher_residual"] for r in records], "s--", ms=3,
              color="C3", label="-H2 vs Fisher residual")  # fmt: skip
    titles = ["held-out gain log((1+L*)/(1+L0))", "direction noise (degrees)", "AN vs natural"]
    for ax, title in zip(axes, titles, strict=True):
        ax.set(xscale="log", xlabel="lines per game at the policy", title=title)
    axes[0].axhline(0, color="k", lw=0.5)
    axes[0].legend(fontsize=7)
    axes[2].legend(loc="upper left", fontsize=7)
    twin.legend(loc="upper right", fontsize=7)
    save(fig, path)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policies", type=int, default=24)
    parser.add_argument("--direction-games", type=int, default=1000)
    parser.add_argument("--scoring-games", type=int, default=500)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument(
        "--trajectories", type=Path, default=Path("runs/reproduce/sweeps/small/tetris")
    )
    parser.add_argument("--out", type=Path, default=Path("runs/tetris_directions"))
    parser.add_argument("--publish", type=Path, help="also copy the report and figure here")
    args = parser.parse_args(argv)
    for key in ("policies", "direction_games", "scoring_games", "threads"):
        if getattr(args, key) < (2 if key != "threads" else 1):
            raise SystemExit(f"tetris_directions: --{key.replace('_', '-')} is too small")
    begun = time.perf_counter()
    policies = pick_policies(trajectories(args.trajectories), args.policies)
    (args.out / "policies").mkdir(parents=True, exist_ok=True)
    records = []
    for index, policy in enumerate(policies):
        saved = args.out / "policies" / f"{index}.json"
        if not saved.exists():
            record = measure(policy, index, args.direction_games, args.scoring_games, args.threads)
            saved.write_text(json.dumps(record))
            print(f"tetris_directions: policy {index} ({record['lines']:.1f} lines/game) done")
        records.append(json.loads(saved.read_text()))
    settings = (
        f"`python -m pgn.experiments.tetris_directions --policies {args.policies} "
        f"--direction-games {args.direction_games} --scoring-games {args.scoring_games}` "
        f"(this invocation {time.perf_counter() - begun:,.0f} s, {args.threads} threads; "
        f"finished policies are not re-measured). Step set {list(STEPS)} on unit directions."
    )
    text = report(records, settings)
    (args.out / "tetris_directions.md").write_text(text)
    figure(records, args.out / "tetris_directions.png")
    copy_out([args.out / "tetris_directions.md", args.out / "tetris_directions.png"], args.publish)
    print(text)


if __name__ == "__main__":
    main()
