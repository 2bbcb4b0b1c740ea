"""`make reproduce`: run the main job's sweeps through the `pgn` CLI, then report them.

    python -m pgn.experiments.reproduce --scale small|paper --out runs/reproduce [--only PART]

The figures and tables are copied to docs/results/ (docs/results/paper/ at the paper's scale), and
the records the claims are computed from (one CSV per sweep) to docs/results/data/<scale>/.

Each sweep is an ordinary Hydra multirun (printed before it runs, so it can be re-run by hand)
with the joblib launcher on both cores. Runs resume (resume=true), so a killed `make reproduce`
continues where it stopped; a finished run is not re-run.
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

from pgn.experiments import arm as report_arm
from pgn.experiments import claims, includes
from pgn.experiments import nonlinear as report_nonlinear
from pgn.experiments import tetris as report_tetris
from pgn.experiments.jobs import run_jobs, run_sweep
from pgn.experiments.sweeps import (
    SCALES,
    arm_sweeps,
    arm_tuning_sweep,
    extended,
    nonlinear_grids,
    nonlinear_sweeps,
    nonlinear_tuning_sweeps,
    tabular_parts,
    tabular_sweeps,
    tetris_sweeps,
)
from pgn.experiments.tabular import report


def reproduce_tabular(scale: dict, sweeps: Path, out: Path) -> None:
    for overrides in tabular_sweeps(scale, sweeps):
        run_sweep(overrides)
    for name, size in tabular_parts(scale):
        states = f"{size[0].split('=')[1]} states, " if size else ""
        title = (
            f"Random tabular MDPs ({states}{scale['repetitions']} instances, "
            f"{scale['iterations']} iterations)"
        )
        print(report(sweeps / name, out / name, title))


def reproduce_tetris(scale: dict, sweeps: Path, out: Path) -> None:
    for overrides in tetris_sweeps(scale, sweeps):
        run_sweep(overrides)
    title = f"Tetris 10 x 20, tetris_{scale['preset']}"
    print(report_tetris.report(sweeps / "tetris", out / "tetris", title))


def reproduce_arm(scale: dict, sweeps: Path, out: Path) -> None:
    run_sweep(arm_tuning_sweep(scale, sweeps))
    choices = report_arm.choose(report_arm.records(report_arm.arm_runs(sweeps / "arm_tuning")))
    run_jobs(arm_sweeps(scale, sweeps, choices))
    title = f"3-link arm, arm_{scale['preset']}: exact statistics"
    print(report_arm.report(sweeps / "arm", out / "arm", title, sweeps / "arm_tuning"))


def tune_nonlinear(scale: dict, sweeps: Path) -> dict[str, float]:
    """Each optimiser's best scale on the tuning rows: the preset's grids first, then each grid
    grown past the edge its best scale lies on (sweeps.extended), until every best lies inside."""
    original = nonlinear_grids(scale)
    grids, added = {name: list(g) for name, g in original.items()}, original
    while added:
        for overrides in nonlinear_tuning_sweeps(scale, sweeps, added):
            run_sweep(overrides)
        best = report_nonlinear.best_scales(report_nonlinear.finished(sweeps / "nonlinear"))
        added = {n: extended(grids[n], best[n], original[n]) for n in grids}
        added = {n: a for n, a in added.items() if a}
        for name, scales in added.items():
            grids[name] = sorted(grids[name] + scales)
    return best


def reproduce_nonlinear(scale: dict, sweeps: Path, out: Path) -> None:
    for overrides in nonlinear_sweeps(scale, sweeps, tune_nonlinear(scale, sweeps)):
        run_sweep(overrides)
    print(report_nonlinear.report(sweeps / "nonlinear", out / "nonlinear"))


# the hand-written docs whose tables are included from the published reports
DOCS = [Path("README.md"), *sorted(Path("docs").glob("*.md"))]
DOCS += sorted(Path("docs/experiments").glob("*.md"))
PARTS = {
    "tabular": reproduce_tabular,
    "tetris": reproduce_tetris,
    "arm": reproduce_arm,
    "nonlinear": reproduce_nonlinear,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", choices=sorted(SCALES), default="small")
    parser.add_argument("--out", type=Path, default=Path("runs/reproduce"))
    parser.add_argument(
        "--only", choices=list(PARTS), action="append", help="run only these (repeatable)"
    )
    args = parser.parse_args()
    scale = SCALES[args.scale]
    sweeps = args.out / "sweeps" / args.scale
    started = time.perf_counter()
    for part in args.only or PARTS:
        begun = time.perf_counter()
        PARTS[part](scale, sweeps, args.out)
        print(f"pgn reproduce: {part} took {time.perf_counter() - begun:.0f} s", flush=True)
    data = args.out / "data" / args.scale  # the records every claim is computed from
    claims.extract(sweeps, data)
    claims.report(data, args.out / "claims.md")
    print(f"pgn reproduce: claims written to {args.out / 'claims.md'} from {data}")
    published = Path("docs/results") if args.scale == "small" else Path("docs/results/paper")
    published.mkdir(parents=True, exist_ok=True)
    for path in sorted(args.out.glob("*.png")) + sorted(args.out.glob("*.md")):
        shutil.copy(path, published / path.name)
    shutil.copytree(data, Path("docs/results/data") / args.scale, dirs_exist_ok=True)
    for doc in includes.refresh(DOCS):  # the docs' tables, from the reports just published
        print(f"pgn reproduce: refreshed the tables of {doc}")
    print(
        f"pgn reproduce: {args.scale} scale done in {time.perf_counter() - started:.0f} s; "
        f"outputs in {args.out}"
    )


if __name__ == "__main__":
    main()
