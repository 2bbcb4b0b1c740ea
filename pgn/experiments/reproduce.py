"""`make reproduce`: run the main job's sweeps through the `pgn` CLI, then report them.

    python -m pgn.experiments.reproduce --scale small|paper --out runs/reproduce [--only PART]

The figures and tables are copied to docs/results/ (docs/results/paper/ at the paper's scale).

Each sweep is an ordinary Hydra multirun (printed before it runs, so it can be re-run by hand)
with the joblib launcher on both cores. Runs resume (resume=true), so a killed `make reproduce`
continues where it stopped; a finished run is not re-run.
"""

from __future__ import annotations

import argparse
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

from pgn.experiments import arm as report_arm
from pgn.experiments import claims
from pgn.experiments import nonlinear as report_nonlinear
from pgn.experiments import tetris as report_tetris
from pgn.experiments.runs import load_runs
from pgn.experiments.tabular import report
from pgn.steps.line_search import INITIALISATIONS, METHODS
from pgn.tasks.arm import NOISE_PROTOCOLS

ALL_BUT_EM = (
    "steepest,natural,approximate_newton,diagonal_newton,newton,gauss_newton,diagonal_gauss_newton"
)
# tabular sizes: None keeps tabular_compare's 12 states in one sweep (sweeps/tabular); at the
# paper's scale one sweep per size S (sweeps/tabular_S<S>), issue 9's S in {10, 50, 200}
SCALES = {
    "small": {"repetitions": 8, "iterations": 25, "preset": "small", "sizes": None},
    "paper": {"repetitions": 32, "iterations": 60, "preset": "paper", "sizes": (10, 50, 200)},
}
TETRIS_OPTIMISERS = (
    "steepest,natural,diagonal_newton,approximate_newton,gauss_newton,diagonal_gauss_newton"
)


def tabular_parts(scale: dict) -> list[tuple[str, list[str]]]:
    """(sweep directory name, the overrides that choose its MDP size) per tabular size."""
    if scale["sizes"] is None:
        return [("tabular", [])]
    return [(f"tabular_S{n}", [f"env.n_states={n}"]) for n in scale["sizes"]]


def tabular_sweeps(scale: dict, sweeps: Path) -> list[list[str]]:
    jobs = []
    for name, size in tabular_parts(scale):
        common = [
            "experiment=tabular_compare",
            *size,
            f"seeds.n_experiments={scale['repetitions']}",
            f"iterations={scale['iterations']}",
            "resume=true",
            "hydra/launcher=joblib",
            "hydra.launcher.n_jobs=2",
            f"hydra.sweep.dir={sweeps / name}",
        ]
        jobs += [
            [*common, "env.estimator=exact", "step=line_search", f"optimiser={ALL_BUT_EM}"],
            [*common, "env.estimator=exact", "step=fixed", "optimiser=em"],
            [*common, "env.estimator=forward", "step=step_set", f"optimiser={ALL_BUT_EM}"],
            [*common, "env.estimator=forward", "step=fixed", "optimiser=em"],
        ]
    return jobs


def _sweep(experiment: str, directory: Path, *overrides: str) -> list[str]:
    return [
        f"experiment={experiment}",
        *overrides,
        "resume=true",
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        f"hydra.sweep.dir={directory}",
    ]


def tetris_sweeps(scale: dict, sweeps: Path) -> list[list[str]]:
    return [
        _sweep(f"tetris_{scale['preset']}", sweeps / "tetris", f"optimiser={TETRIS_OPTIMISERS}")
    ]


def preset(experiment: str):
    """The composed config of an experiment preset."""
    from hydra import compose, initialize_config_dir

    from pgn.cli import CONFIG_DIR

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose("config", overrides=[f"experiment={experiment}"])


def preset_rows(experiment: str) -> tuple[str, str]:
    """The preset's evaluated and tuning rows of the seed matrices, as sweep ranges."""
    seeds = preset(experiment).seeds
    evaluated = seeds.n_experiments - seeds.tuning
    return f"range(0,{evaluated})", f"range({evaluated},{seeds.n_experiments})"


def preset_lanes(experiment: str) -> tuple[list[str], list[str]]:
    """The preset's evaluated and tuning rows as lanes of one job each (seeds.lanes)."""
    seeds = preset(experiment).seeds
    evaluated = seeds.n_experiments - seeds.tuning
    return (
        ["seeds.repetition=0", f"seeds.lanes={evaluated}"],
        [f"seeds.repetition={evaluated}", f"seeds.lanes={seeds.tuning}"],
    )


def arm_tuning_sweep(scale: dict, sweeps: Path) -> list[str]:
    """Every gradient optimiser of the preset with every (line search, first trial) pair of
    supplement 6.7, on the tuning instances (one job's lanes), sigma learned."""
    experiment = f"arm_{scale['preset']}"
    grid = preset(experiment).sweeps
    return _sweep(
        experiment,
        sweeps / "arm_tuning",
        f"optimiser={','.join(grid.optimisers)}",
        f"step.method={','.join(METHODS)}",
        f"step.initialisation={','.join(INITIALISATIONS)}",
        "env.noise=learned",
        f"iterations={grid.tuning_iterations}",
        *preset_lanes(experiment)[1],
    )


def arm_sweeps(scale: dict, sweeps: Path, choices: dict[str, dict]) -> list[list[str]]:
    """Each optimiser with its tuned line search (EM with its M-step) on the evaluated instances
    (one job's lanes), under the three noise protocols."""
    experiment = f"arm_{scale['preset']}"
    common = [f"env.noise={','.join(NOISE_PROTOCOLS)}", *preset_lanes(experiment)[0]]
    tuned = [
        _sweep(
            experiment,
            sweeps / "arm",
            f"optimiser={optimiser}",
            f"step.method={choice['method']}",
            f"step.initialisation={choice['initialisation']}",
            *common,
        )
        for optimiser, choice in sorted(choices.items(), key=lambda item: _arm_order(item[0]))
    ]
    return [*tuned, _sweep(experiment, sweeps / "arm", "optimiser=em", "step=fixed", *common)]


def _arm_order(optimiser: str) -> tuple[int, str]:
    """Approximate Newton and Newton's method first: they stop early, and the claims turn on
    their seconds, which a long run should measure before anything else shares the cores."""
    return (0 if optimiser in ("approximate_newton", "newton") else 1, optimiser)


def nonlinear_tuning_sweeps(scale: dict, sweeps: Path) -> list[list[str]]:
    """Every optimiser's grid of scales (the preset's `sweeps`) on the tuning repetitions."""
    experiment = f"nonlinear_{scale['preset']}"
    rows = f"seeds.repetition={preset_rows(experiment)[1]}"
    return [
        _sweep(
            experiment,
            sweeps / "nonlinear",
            f"optimiser={name}",
            f"step={grid.step}",
            "step.alpha=" + ",".join(f"{a:g}" for a in grid.alpha),
            rows,
        )
        for name, grid in preset(experiment).sweeps.items()
    ]


def nonlinear_sweeps(scale: dict, sweeps: Path, best: dict[str, float]) -> list[list[str]]:
    """Each optimiser at its tuned scale, and EM, on the evaluated repetitions."""
    experiment = f"nonlinear_{scale['preset']}"
    rows = f"seeds.repetition={preset_rows(experiment)[0]}"
    tuned = [
        _sweep(
            experiment,
            sweeps / "nonlinear",
            f"optimiser={name}",
            f"step={grid.step}",
            f"step.alpha={best[name]:g}",
            rows,
        )
        for name, grid in preset(experiment).sweeps.items()
    ]
    return [*tuned, _sweep(experiment, sweeps / "nonlinear", "optimiser=em", "step=fixed", rows)]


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
    choices = report_arm.choose(report_arm.arm_runs(sweeps / "arm_tuning"))
    run_jobs(arm_sweeps(scale, sweeps, choices))
    title = f"3-link arm, arm_{scale['preset']}: exact statistics"
    print(report_arm.report(sweeps / "arm", out / "arm", title, sweeps / "arm_tuning"))


def reproduce_nonlinear(scale: dict, sweeps: Path, out: Path) -> None:
    for overrides in nonlinear_tuning_sweeps(scale, sweeps):
        run_sweep(overrides)
    tuning = [r for r in load_runs(sweeps / "nonlinear") if r["summary"] is not None]
    for overrides in nonlinear_sweeps(scale, sweeps, report_nonlinear.best_scales(tuning)):
        run_sweep(overrides)
    print(report_nonlinear.report(sweeps / "nonlinear", out / "nonlinear"))


PARTS = {
    "tabular": reproduce_tabular,
    "tetris": reproduce_tetris,
    "arm": reproduce_arm,
    "nonlinear": reproduce_nonlinear,
}


def sweep_jobs(overrides: list[str]) -> list[list[str]]:
    """The single runs a multirun of these overrides makes, each with the run directory Hydra
    gives it (hydra.sweep.dir / override_dirname, conf/config.yaml's rule: the task overrides
    sorted, the excluded keys left out, joined by '/')."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    sweep_dir = next(o.split("=", 1)[1] for o in overrides if o.startswith("hydra.sweep.dir="))
    task = [o for o in overrides if not o.startswith("hydra")]
    composed = preset_config(task)
    excluded = set(composed.hydra.job.config.override_dirname.exclude_keys)
    given = {o.split("=", 1)[0] for o in task}
    # the preset's own sweep (hydra.sweeper.params), as Hydra's basic sweeper adds it
    params = composed.hydra.sweeper.get("params") or {}
    task = [f"{k}={v}" for k, v in params.items() if k not in given] + task
    jobs = []
    parsed = OverridesParser.create().parse_overrides(task)
    for batch in BasicSweeper.split_arguments(parsed, None):
        for job in batch:
            kept = sorted(o for o in job if o.split("=", 1)[0] not in excluded)
            jobs.append([*job, f"hydra.run.dir='{Path(sweep_dir, '/'.join(kept))}'"])
    return jobs


def preset_config(overrides: list[str]):
    """The config these overrides compose, with Hydra's own section, as a multirun sees it."""
    from hydra import compose, initialize_config_dir

    from pgn.cli import CONFIG_DIR

    plain = [o for o in overrides if "," not in o.split("=", 1)[1]]  # a sweep's values: any one
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose("config", overrides=plain, return_hydra_config=True)


def run_jobs(sweeps: list[list[str]], workers: int = 2) -> None:
    """Every job of several sweeps as single runs in one queue, `workers` at a time: where each
    sweep has a few jobs (the arm's three noise protocols of one optimiser), running sweep after
    sweep left a core idle behind each sweep's slowest job (30 minutes behind the diagonal
    method's fixed-sigma job at the paper's scale)."""
    from concurrent.futures import ThreadPoolExecutor

    jobs = [job for overrides in sweeps for job in sweep_jobs(overrides)]

    def run(job):
        command = [sys.executable, "-m", "pgn", *job, "progress=false"]
        print("+ pgn " + " ".join(shlex.quote(o) for o in job), flush=True)
        return job, subprocess.run(command).returncode

    with ThreadPoolExecutor(workers) as pool:
        failed = [job for job, code in pool.map(run, jobs) if code != 0]
    if failed:
        shown = "; ".join(" ".join(job) for job in failed)
        raise SystemExit(f"pgn reproduce: {len(failed)} runs failed: {shown}")


def run_sweep(overrides: list[str]) -> None:
    command = [sys.executable, "-m", "pgn", "-m", *overrides]
    print("+ pgn -m " + " ".join(shlex.quote(o) for o in overrides), flush=True)
    if subprocess.run(command).returncode != 0:
        raise SystemExit(f"pgn reproduce: the sweep failed: pgn -m {' '.join(overrides)}")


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
    claims.report(sweeps, args.out / "claims.md")
    print(f"pgn reproduce: claims written to {args.out / 'claims.md'}")
    published = Path("docs/results") if args.scale == "small" else Path("docs/results/paper")
    published.mkdir(parents=True, exist_ok=True)
    for path in sorted(args.out.glob("*.png")) + sorted(args.out.glob("*.md")):
        shutil.copy(path, published / path.name)
    print(
        f"pgn reproduce: {args.scale} scale done in {time.perf_counter() - started:.0f} s; "
        f"outputs in {args.out}"
    )


if __name__ == "__main__":
    main()
