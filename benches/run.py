"""`make bench`: run every benchmark and rewrite BENCHMARKS.md."""

from __future__ import annotations

import datetime
from pathlib import Path

import torch

from benches import arm, derivatives, estimators, tetris
from benches.common import machine


def main() -> None:
    torch.set_num_threads(1)
    sections = [
        ("Log-policy Hessians (4,000 samples, float64)", derivatives.run()),
        ("Estimators", estimators.run()),
        ("Exact Gaussian inference for the arm (median of 5 interleaved runs)", arm.run()),
        ("The arm's instances batched (median of 3 interleaved runs)", arm.batched(100)),
        ("The arm's training runs as lanes (one job for many instances)", arm.lanes(20, 100)),
        (
            "Tetris simulator (numba kernel; median of 5 interleaved runs of 400 games)",
            tetris.run(),
        ),
    ]
    lines = [
        "# Benchmarks",
        "",
        f"Produced by `make bench` (`python -m benches.run`) on {datetime.date.today()}: "
        f"{machine()}. Each figure is the median of interleaved repetitions after a warm-up; "
        "ratios compare cases measured side by side in the same run.",
        "",
    ]
    for title, rows in sections:
        lines += [f"## {title}", "", *rows, ""]
    text = "\n".join(lines)
    Path("BENCHMARKS.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
