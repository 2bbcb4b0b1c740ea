"""`make bench`: run the benchmarks and rewrite BENCHMARKS.md.

    python -m benches.run                 # every group (make bench)
    python -m benches.run --only arm      # re-run one group; the others' sections are kept

Each section says when and by which command it was measured.
"""

from __future__ import annotations

import argparse
import datetime
import re
from pathlib import Path

import torch

from benches import actor_critic, arm, derivatives, estimators, hessian_free, tetris
from benches.common import machine

OUT = Path("BENCHMARKS.md")
GROUPS = {
    "derivatives": [("Log-policy Hessians (4,000 samples, float64)", derivatives.run)],
    "estimators": [("Estimators", estimators.run)],
    "arm": [
        ("Exact Gaussian inference for the arm (median of 5 interleaved runs)", arm.run),
        ("The arm's instances batched (median of 3 interleaved runs)", lambda: arm.batched(100)),
        (
            "The arm's training runs as lanes (one job for many instances)",
            lambda: arm.lanes(20, 100),
        ),
    ],
    "hessian_free": [
        (
            "One Hessian-free direction for an MLP policy (each size in a fresh process)",
            hessian_free.run,
        )
    ],
    "actor_critic": [
        (
            "The actor-critic estimator, one iteration (env=gymnasium's preset)",
            actor_critic.run,
        )
    ],
    "tetris": [
        ("Tetris simulator (numba kernel; rates: median of 9 interleaved runs)", tetris.run)
    ],
}


def _kept_sections() -> dict[str, str]:
    """The sections of the current BENCHMARKS.md by title (their body, provenance line included)."""
    if not OUT.exists():
        return {}
    parts = re.split(r"^## (.+)$", OUT.read_text(), flags=re.M)
    return {title: body.strip("\n") for title, body in zip(parts[1::2], parts[2::2], strict=True)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=sorted(GROUPS), action="append")
    parser.add_argument("--note", default="", help="said in the sections' provenance line")
    args = parser.parse_args()
    torch.set_num_threads(1)
    command = (
        "make bench"
        if not args.only
        else "python -m benches.run " + " ".join(f"--only {g}" for g in args.only)
    )
    note = f" {args.note}" if args.note else ""
    stamp = f"_Measured on {datetime.date.today()} by `{command}`: {machine()}.{note}_"
    sections = _kept_sections()
    for group in args.only or GROUPS:
        for title, run in GROUPS[group]:
            sections[title] = stamp + "\n\n" + "\n".join(run())
    lines = [
        "# Benchmarks",
        "",
        "Written by `make bench` (`python -m benches.run`; `--only GROUP` re-runs one group of "
        f"{', '.join(GROUPS)} and keeps the rest). Each figure is the median of interleaved "
        "repetitions after a warm-up; ratios compare cases measured side by side in the same run, "
        "so they hold on a loaded machine where absolute rates do not.",
        "",
    ]
    for group in GROUPS:
        for title, _ in GROUPS[group]:
            if title in sections:
                lines += [f"## {title}", "", sections[title], ""]
    text = "\n".join(lines)
    OUT.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
