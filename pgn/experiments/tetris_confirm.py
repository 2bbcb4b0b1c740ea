"""The pre-registered Tetris confirmation (issue 24, item 3): runs and tests exactly what
docs/preregistration/tetris_confirmation.yaml fixes, on seeds the exploratory tetris_claim never
used.

    python -m pgn.experiments.tetris_confirm [--out runs/tetris_confirm] [--workers 1]
        [--report-only] [--publish DIR] [--from-data docs/results/data/tetris_confirm.csv]

The runs are tetris_claim's protocol (its sweep, scores and pairs: pgn.experiments.tetris_claim)
for the plan's optimisers and master seed. The primary test is the plan's one pair at its mark:
the paired t on d = log(1 + L_AN) - log(1 + L_other) with the verdict rule
pgn.experiments.paired.verdict_mean at the plan's alpha, given only once every planned
repetition has finished. Everything else in the report is labelled secondary.

With --publish the per-run scores (log(1 + L) at every iteration, one row a run) are written
beside the report as data/tetris_confirm.csv; --from-data rebuilds the report from that file
alone, byte for byte, without the runs.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from pgn.experiments.paired import paired_t, sign_test, verdict_mean
from pgn.experiments.tetris_claim import MARKS, scores, sweep, write

PLAN = Path(__file__).resolve().parents[2] / "docs/preregistration/tetris_confirmation.yaml"


def load_plan(path: Path) -> dict:
    """The pre-registration, checked for the keys this module reads."""
    plan = OmegaConf.to_container(OmegaConf.load(path))
    missing = [k for k in ("optimisers", "master", "repetitions", "primary") if k not in plan]
    missing += [f"primary.{k}" for k in ("reference", "other", "mark", "alpha")
                if k not in plan.get("primary", {})]  # fmt: skip
    if missing:
        raise SystemExit(f"tetris_confirm: {path} lacks {', '.join(missing)}")
    return plan


def test_pair(values: dict, reference: str, other: str, mark: int, alpha: float) -> dict:
    """The paired t and sign test of reference against other at one mark, on the repetitions
    both finished: {"n", "t", "sign", "verdict"} (verdict at alpha, no adjustment)."""
    shared = sorted(set(values.get(reference, {})) & set(values.get(other, {})))
    ours = np.array([values[reference][r][mark] for r in shared])
    theirs = np.array([values[other][r][mark] for r in shared])
    t = paired_t(ours - theirs)
    return {"n": len(shared), "t": t, "sign": sign_test(-ours, -theirs),
            "verdict": verdict_mean(t.mean, t.p, alpha)}  # fmt: skip


def _row(label: str, mark: int, entry: dict, verdict: str) -> str:
    t, sign = entry["t"], entry["sign"]
    return (
        f"| {label} | {mark} | {entry['n']} | {math.exp(t.mean):.3f} [{math.exp(t.low):.3f}, "
        f"{math.exp(t.high):.3f}] | {t.sd:.3f} | {t.p:.3g} | {sign.wins}-{sign.losses} "
        f"(p {sign.p:.3g}) | {verdict} |"
    )


def report(values: dict, plan: dict) -> str:
    """The markdown report: the primary verdict (or how many repetitions are still missing),
    then the secondary rows."""
    primary = plan["primary"]
    reference, other, mark, alpha = (primary[k] for k in ("reference", "other", "mark", "alpha"))
    done = len(set(values.get(reference, {})) & set(values.get(other, {})))
    lines = [
        "# Tetris: the pre-registered confirmation (tetris_confirm)",
        "",
        f"Plan: docs/preregistration/tetris_confirmation.yaml ({plan['repetitions']} repetitions "
        f"of experiment=tetris_claim on seeds.master {plan['master']}, "
        f"{' and '.join(plan['optimisers'])}). d = log(1 + L_{reference}) - log(1 + L_{other}); "
        "ratio = exp(mean d) with its 95% t interval.",
        "",
        "| test | iteration | n | ratio [95% interval] | sd of d | t p | sign test "
        "(won-lost) | verdict |",
        "|---|---|---|---|---|---|---|---|",
    ]
    if done < 2:
        return "\n".join(lines[:4]) + f"\nNo result: {done} of {plan['repetitions']} finished.\n"
    entry = test_pair(values, reference, other, mark, alpha)
    complete = done >= plan["repetitions"]
    verdict = entry["verdict"] if complete else f"none yet ({done} of {plan['repetitions']})"
    lines.append(_row(f"**primary**: {reference} vs {other}", mark, entry, f"**{verdict}**"))
    for k in (m for m in MARKS if m != mark):
        secondary = test_pair(values, reference, other, k, alpha)
        lines.append(_row("secondary", k, secondary, f"({secondary['verdict']})"))
    return "\n".join(lines) + "\n"


def save_scores(values: dict, path: Path) -> None:
    """values ({optimiser: {repetition: (K + 1,) log scores}}) as CSV: optimiser, repetition,
    then the K + 1 scores in repr (exact) form."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as handle:
        rows = csv.writer(handle)
        for name in sorted(values):
            for rep in sorted(values[name]):
                rows.writerow([name, rep, *(repr(float(x)) for x in values[name][rep])])


def load_scores(path: Path) -> dict:
    """The values save_scores wrote."""
    values: dict = {}
    with open(path, newline="") as handle:
        for name, rep, *logs in csv.reader(handle):
            values.setdefault(name, {})[int(rep)] = np.array([float(x) for x in logs])
    return values


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plan", type=Path, default=PLAN)
    parser.add_argument("--out", type=Path, default=Path("runs/tetris_confirm"))
    parser.add_argument("--workers", type=int, default=1, help="runs at a time")
    parser.add_argument("--publish", type=Path, help="also copy the report and figure here")
    parser.add_argument("--report-only", action="store_true", help="report the runs found")
    parser.add_argument("--from-data", type=Path, help="report from a published scores file")
    args = parser.parse_args(argv)
    if args.workers < 1:
        raise SystemExit(f"tetris_confirm: --workers must be >= 1, got {args.workers}")
    plan = load_plan(args.plan)
    if args.from_data is not None:
        values = load_scores(args.from_data)
    else:
        if not args.report_only:
            variant = [f"seeds.master={plan['master']}"]
            sweep(args.out, plan["repetitions"], variant, tuple(plan["optimisers"]), args.workers)
        values = scores(args.out / "sweep")
    write(args.out / "tetris_confirm", report(values, plan), values, args.publish)
    if args.publish is not None:
        save_scores(values, args.publish / "data" / "tetris_confirm.csv")


if __name__ == "__main__":
    main()
