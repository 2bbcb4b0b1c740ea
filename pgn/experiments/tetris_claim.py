"""Does approximate Newton beat steepest ascent, natural gradient and its diagonal on Tetris?
(issue 8, item 3: `experiment=tetris_claim`, conf/experiment/tetris_claim.yaml)

    python -m pgn.experiments.tetris_claim [--repetitions N] [--out runs/tetris_claim]
        [--publish DIR] [--tolerance Z --master M]

Runs (or resumes) `pgn -m experiment=tetris_claim optimiser=OPTIMISERS seeds.n_experiments=N`,
every job one core, then reports. Repetition r of every optimiser shares its start, its seed
matrix and hence every game's pieces (common random numbers across optimisers).

Statistic: per repetition, the log score s = log(1 + L), L the mean lines per game at the
policy of iteration k (the 1,000 direction games played there; at the last iteration the 1,000
fresh final games), at the marks k = MARKS. Each pair (approximate Newton, B) is compared on the
paired differences s_AN - s_B: their mean with its t interval (exp of it: the ratio of 1 + L),
the paired t p-value, Holm-adjusted over the three pairs of a mark, with the sign test beside
it. Verdict rule (pgn.experiments.paired.verdict_mean): supported if the adjusted t p < 0.05
and the mean difference is > 0, not supported if < 0, else inconclusive. The t test is the
primary one here because log scores of repetitions are near normal and, unlike times to a
target, never censored.

Power: from the measured standard deviation sd of each pair's differences, the repetitions a
paired t test at alpha = 0.05 / 3 (Holm's first, strictest step) needs to detect, with power
0.8, a 2x difference (log 2) and a 25% one (log 1.25) in 1 + L
(pgn.experiments.paired.sample_size). How the repetitions were sized, and why those from
REPLICATION = 12 on are also reported alone (they were added after the first 12 had been
seen): docs/experiments/tetris.md, "Tetris: the claim". Its pre-registered confirmation on
fresh seeds is pgn.experiments.tetris_confirm.

A variant, chosen after those results (so run on a fresh master seed, M = 1, and reported apart,
in OUT's name): `--tolerance Z` sets step.tolerance, the step set's one-standard-error rule (the
smallest step whose 200-game score is within Z standard errors of the best; pgn.steps.step_set),
the change meant to stop a 5% score difference from multiplying |w| by 15 in one step. Stated
before it was run: Z = 1, 12 repetitions (the replication's power rows ask for 8-15 to detect 2x),
and the protocol's test unchanged (the three pairs at both marks, Holm within a mark).
"""

from __future__ import annotations

import argparse
import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from pgn.core.standard_error import mean_and_stderr
from pgn.experiments.jobs import run_jobs
from pgn.experiments.paired import holm, paired_t, sample_size, sign_test, verdict_mean
from pgn.experiments.runs import copy_out, save

OPTIMISERS = ("steepest", "natural", "diagonal_newton", "approximate_newton")
REFERENCE = "approximate_newton"
MARKS = (12, 30)
REPLICATION = 12  # repetitions from this one on form the replication (module docstring)
ALPHA, POWER = 0.05 / 3, 0.8
EFFECTS = {"2x": math.log(2.0), "25%": math.log(1.25)}


def sweep(
    out: Path,
    repetitions: int,
    variant: list[str],
    optimisers: tuple[str, ...] = OPTIMISERS,
    workers: int = 2,
) -> Path:
    """Run (or resume) the sweep into OUT/sweep, `workers` runs at a time; `variant`: the extra
    overrides (main)."""
    directory = out / "sweep"
    run_jobs(
        [
            [
                "experiment=tetris_claim",
                f"optimiser={','.join(optimisers)}",
                f"seeds.n_experiments={repetitions}",
                *variant,
                "env.threads=1",
                "resume=true",
                "tensorboard=false",
                f"hydra.sweep.dir={directory}",
            ]
        ],
        workers,
    )
    return directory


def _finished(directory: Path):
    """(config, history rows, summary) of every finished run under directory, in path order."""
    for path in sorted(directory.rglob("summary.json")):
        config = OmegaConf.load(path.parent / "config.yaml")
        rows = [json.loads(x) for x in (path.parent / "history.jsonl").read_text().splitlines()]
        yield config, rows, json.loads(path.read_text())


def scores(directory: Path) -> dict[str, dict[int, np.ndarray]]:
    """{optimiser: {repetition: log(1 + L_k) for k = 0..iterations}} of the finished runs."""
    out = defaultdict(dict)
    for config, rows, summary in _finished(directory):
        lines = [r["objective/estimate"] for r in rows[1:]] + [summary["objective"]]
        out[config.optimiser.name][int(config.seeds.repetition)] = np.log1p(np.array(lines))
    return out


def steps(directory: Path) -> dict[str, dict[str, np.ndarray]]:
    """{optimiser: {"top": share of a run's iterations whose unit step is the step set's largest,
    "backed_off": share the tolerance took below the best score's step (0 without one),
    "largest_norm": the largest |w_k| of the run}}, one entry per finished run."""
    out = defaultdict(lambda: defaultdict(list))
    for config, rows, _ in _finished(directory):
        top, taken = max(config.step.candidates), [r["step/unit_step"] for r in rows[1:]]
        best = [r.get("step/argmax_step", r["step/unit_step"]) for r in rows[1:]]
        entry = out[config.optimiser.name]
        entry["top"].append(np.mean([a == top for a in taken]))
        entry["backed_off"].append(np.mean([a < b for a, b in zip(taken, best, strict=True)]))
        entry["largest_norm"].append(max(float(np.linalg.norm(r["params"])) for r in rows))
    return {name: {k: np.array(v) for k, v in entry.items()} for name, entry in out.items()}


def pairs(values: dict[str, dict[int, np.ndarray]], mark: int, since: int = 0) -> list[dict]:
    """The three pairs' statistics at one mark (module docstring) on the repetitions numbered
    `since` and above, Holm within the mark."""
    found = []
    for other in OPTIMISERS:
        if other == REFERENCE or other not in values or REFERENCE not in values:
            continue
        shared = sorted(r for r in set(values[REFERENCE]) & set(values[other]) if r >= since)
        if len(shared) < 2:
            continue
        ours = np.array([values[REFERENCE][r][mark] for r in shared])
        theirs = np.array([values[other][r][mark] for r in shared])
        found.append({"other": other, "n": len(shared), "t": paired_t(ours - theirs),
                      "sign": sign_test(-ours, -theirs)})  # fmt: skip
    for entry, p in zip(found, holm([e["t"].p for e in found]) if found else [], strict=True):
        entry["holm"] = p
        entry["verdict"] = verdict_mean(entry["t"].mean, p)
        entry["needed"] = {
            name: sample_size(entry["t"].sd, delta, ALPHA, POWER) if entry["t"].sd > 0 else 2
            for name, delta in EFFECTS.items()
        }
    return found


def report(
    values: dict[str, dict[int, np.ndarray]], settings: str, taken: dict | None = None
) -> str:
    """The markdown report: scores at the marks, the pairs (and the replication's), and with
    `taken` (steps()) how far each optimiser's steps went."""
    lines = [
        "# Tetris: does approximate Newton beat the others? (tetris_claim)",
        "",
        settings,
        "",
        "| optimiser | repetitions | " + " | ".join(
            f"1 + lines/game at {k} (geometric mean) | lowest at {k} (repetition)"
            for k in MARKS) + " |",
        "|---|---|" + "---|---|" * len(MARKS),
    ]  # fmt: skip
    for name in OPTIMISERS:
        if name not in values:
            continue
        runs = sorted(values[name])
        curves = np.array([values[name][r] for r in runs])
        cells = []
        for k in MARKS:
            low = int(np.argmin(curves[:, k]))
            cells.append(f"{math.exp(curves[:, k].mean()):,.1f} | "
                         f"{math.exp(curves[low, k]):,.1f} ({runs[low]})")  # fmt: skip
        lines.append(f"| {name} | {len(curves)} | {' | '.join(cells)} |")
    lines += [
        "",
        "Paired on repetitions: d = log(1 + L_AN) - log(1 + L_B); ratio = exp(mean d) with its "
        "95% t interval; Holm over the three pairs of a mark; verdict on 'approximate Newton "
        "scores higher' (pgn.experiments.paired.verdict_mean). Power: repetitions a paired t test "
        "at alpha "
        f"{ALPHA:.4f} needs for power {POWER} at the measured sd of d.",
        "",
        *PAIRS_HEADER,
        *_pair_rows(values, 0),
    ]
    if taken:
        lines += _steps_table(taken)
    replication = _pair_rows(values, REPLICATION)
    if replication:
        lines += [
            "",
            f"Replication: the repetitions from {REPLICATION} on alone (added after the first "
            f"{REPLICATION} had been seen; this test does not depend on that choice).",
            "",
            *PAIRS_HEADER,
            *replication,
        ]
    return "\n".join(lines) + "\n"


def _steps_table(taken: dict) -> list[str]:
    """The report's lines on how far each optimiser's steps went (steps())."""
    lines = [
        "",
        "Steps: the share of iterations that took the step set's largest step, and that a "
        "tolerance took below the best score's step (mean over runs); the largest |w| of a "
        "run (median and maximum over runs).",
        "",
        "| optimiser | runs | at the set's top | backed off | largest abs(w): median | max |",
        "|---|---|---|---|---|---|",
    ]
    for name in (n for n in OPTIMISERS if n in taken):
        t = taken[name]
        lines.append(
            f"| {name} | {len(t['top'])} | {t['top'].mean():.1%} | {t['backed_off'].mean():.1%}"
            f" | {np.median(t['largest_norm']):,.0f} | {t['largest_norm'].max():,.0f} |"
        )
    return lines


PAIRS_HEADER = (
    "| iteration | pair | n | ratio [95% interval] | sd of d | t p | Holm p | sign test "
    "(won-lost) | verdict | n for 2x | n for 25% |",
    "|---|---|---|---|---|---|---|---|---|---|---|",
)


def _pair_rows(values: dict[str, dict[int, np.ndarray]], since: int) -> list[str]:
    """The markdown rows of pairs(values, mark, since) at every mark (none: no pair has 2)."""
    lines = []
    for mark in MARKS:
        for e in pairs(values, mark, since):
            t = e["t"]
            lines.append(
                f"| {mark} | {REFERENCE} vs {e['other']} | {e['n']} | {math.exp(t.mean):.3f} "
                f"[{math.exp(t.low):.3f}, {math.exp(t.high):.3f}] | {t.sd:.3f} | {t.p:.3g} "
                f"| {e['holm']:.3g} | {e['sign'].wins}-{e['sign'].losses} (p {e['sign'].p:.3g}) "
                f"| {e['verdict']} | {e['needed']['2x']} | {e['needed']['25%']} |"
            )
    return lines


def figure(values: dict[str, dict[int, np.ndarray]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for name in OPTIMISERS:
        if name not in values:
            continue
        curves = np.array(list(values[name].values()))
        k = np.arange(curves.shape[1])
        mean, spread = mean_and_stderr(curves, single=0.0)
        ax.plot(k, np.expm1(mean), label=f"{name} ({len(curves)})")
        ax.fill_between(k, np.expm1(mean - spread), np.expm1(mean + spread), alpha=0.2)
    for mark in MARKS:
        ax.axvline(mark, color="k", lw=0.5, ls=":")
    ax.set(yscale="log", xlabel="iteration", ylabel="lines per game (geometric mean, ± s.e.)",
           title="tetris_claim")  # fmt: skip
    if values:
        ax.legend(fontsize=8)
    save(fig, path)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repetitions", type=int, default=4)
    parser.add_argument("--out", type=Path, default=Path("runs/tetris_claim"))
    parser.add_argument("--publish", type=Path, help="also copy the report and figure here")
    parser.add_argument("--report-only", action="store_true", help="report the runs found")
    parser.add_argument(
        "--tolerance",
        type=float,
        default=0.0,
        help="step.tolerance (the variant in the docstring; 0: the protocol)",
    )
    parser.add_argument("--master", type=int, default=0, help="seeds.master")  # fmt: skip
    args = parser.parse_args(argv)
    if args.repetitions < 2:
        raise SystemExit(f"tetris_claim: --repetitions must be >= 2, got {args.repetitions}")
    if not (0 <= args.tolerance < math.inf) or args.master < 0:
        raise SystemExit(f"tetris_claim: --tolerance must be finite and >= 0 and --master >= 0, "
                         f"got {args.tolerance} and {args.master}")  # fmt: skip
    variant = [f"step.tolerance={args.tolerance:g}", f"seeds.master={args.master}"]
    # the protocol passes neither: its run directories (named by the overrides) stay resumable
    variant = variant if (args.tolerance, args.master) != (0.0, 0) else []
    directory = (
        args.out / "sweep" if args.report_only else sweep(args.out, args.repetitions, variant)
    )
    values = scores(directory)
    command = " ".join(
        ["`python -m pgn.experiments.tetris_claim", f"--repetitions {args.repetitions}"]
        + ([f"--tolerance {args.tolerance:g} --master {args.master}"] if variant else [])
    )
    rule = (f", the smallest step within {args.tolerance:g} standard errors of the best score"
            if args.tolerance else "")  # fmt: skip
    settings = (
        f"{command}` (conf/experiment/tetris_claim.yaml: 30 iterations, 1,000 games a direction, "
        f"step set {{0.5, 2, 8, 32, 128}} on 200 games{rule}, games capped at 2,000 placements; "
        f"seeds.master {args.master})."
    )
    write(
        args.out / args.out.name, report(values, settings, steps(directory)), values, args.publish
    )


def write(prefix: Path, text: str, values: dict, publish: Path | None) -> None:
    """PREFIX.md (text) and PREFIX.png (figure(values)), also copied to `publish`; prints text."""
    prefix.parent.mkdir(parents=True, exist_ok=True)
    written = [prefix.with_suffix(".md"), prefix.with_suffix(".png")]
    written[0].write_text(text)
    figure(values, written[1])
    copy_out(written, publish)
    print(text)


if __name__ == "__main__":
    main()
