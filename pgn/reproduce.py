"""`make reproduce`: run the main job's sweeps through the `pgn` CLI, then report them.

    python -m pgn.reproduce --scale small|paper --out runs/reproduce

Each sweep is an ordinary Hydra multirun (printed before it runs, so it can be re-run by hand)
with the joblib launcher on both cores. Runs resume (resume=true), so a killed `make reproduce`
continues where it stopped; a finished run is not re-run.
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
import time
from pathlib import Path

from pgn import report_tetris
from pgn.report import report

ALL_BUT_EM = "steepest,natural,approximate_newton,diagonal_newton,newton"
SCALES = {
    "small": {"repetitions": 8, "iterations": 25, "tetris": "tetris_small"},
    "paper": {"repetitions": 32, "iterations": 60, "tetris": "tetris_paper"},
}
TETRIS_OPTIMISERS = "steepest,natural,diagonal_newton,approximate_newton"


def tabular_sweeps(scale: dict, sweeps: Path) -> list[list[str]]:
    common = [
        "experiment=tabular_compare",
        f"seeds.n_experiments={scale['repetitions']}",
        f"iterations={scale['iterations']}",
        "progress=false",
        "resume=true",
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        f"hydra.sweep.dir={sweeps / 'tabular'}",
    ]
    return [
        [*common, "env.estimator=exact", "step=line_search", f"optimiser={ALL_BUT_EM}"],
        [*common, "env.estimator=exact", "step=fixed", "optimiser=em"],
        [*common, "env.estimator=forward", "step=step_set", f"optimiser={ALL_BUT_EM}"],
        [*common, "env.estimator=forward", "step=fixed", "optimiser=em"],
    ]


def tetris_sweep(scale: dict, sweeps: Path) -> list[str]:
    return [
        f"experiment={scale['tetris']}",
        f"optimiser={TETRIS_OPTIMISERS}",
        "progress=false",
        "resume=true",
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        f"hydra.sweep.dir={sweeps / 'tetris'}",
    ]


def run_sweep(overrides: list[str]) -> None:
    command = [sys.executable, "-m", "pgn", "-m", *overrides]
    print("+ pgn -m " + " ".join(shlex.quote(o) for o in overrides), flush=True)
    if subprocess.run(command).returncode != 0:
        raise SystemExit(f"pgn.reproduce: the sweep failed: pgn -m {' '.join(overrides)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", choices=sorted(SCALES), default="small")
    parser.add_argument("--out", type=Path, default=Path("runs/reproduce"))
    args = parser.parse_args()
    scale = SCALES[args.scale]
    sweeps = args.out / "sweeps" / args.scale
    started = time.perf_counter()
    for overrides in tabular_sweeps(scale, sweeps):
        run_sweep(overrides)
    title = (
        f"Random tabular MDPs ({scale['repetitions']} instances, {scale['iterations']} iterations)"
    )
    print(report(sweeps / "tabular", args.out / "tabular", title))
    run_sweep(tetris_sweep(scale, sweeps))
    print(
        report_tetris.report(
            sweeps / "tetris", args.out / "tetris", f"Tetris 10 x 20, {scale['tetris']}"
        )
    )
    print(
        f"pgn.reproduce: {args.scale} scale done in {time.perf_counter() - started:.0f} s; "
        f"outputs in {args.out}"
    )


if __name__ == "__main__":
    main()
