"""The sweeps of `make reproduce` at each scale (SCALES): the Hydra overrides of every experiment's
multiruns, read from the experiment presets (conf/experiment/), where the paper's numbers live."""

from __future__ import annotations

from pathlib import Path

from pgn.steps.line_search import INITIALISATIONS, METHODS
from pgn.tasks.arm import NOISE_PROTOCOLS

ALL_BUT_EM = (
    "steepest,natural,approximate_newton,diagonal_newton,newton,gauss_newton,diagonal_gauss_newton"
)
# tabular sizes: None keeps tabular_compare's 12 states in one sweep (sweeps/tabular); at the
# paper's scale one sweep per size S (sweeps/tabular_S<S>), issue 9's S in {10, 50, 200}
# seeds.master: the small scale's is the one docs/preregistration/claims.yaml fixed before its runs
# (fresh: earlier small runs used 0); the paper scale's published runs used 0
SCALES = {
    "small": {"repetitions": 8, "iterations": 25, "preset": "small", "sizes": None, "master": 3},
    "paper": {
        "repetitions": 32,
        "iterations": 60,
        "preset": "paper",
        "sizes": (10, 50, 200),
        "master": 0,
    },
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
            f"seeds.master={scale['master']}",
            "resume=true",
            "hydra/launcher=joblib",
            "hydra.launcher.n_jobs=2",
            f"hydra.sweep.dir={sweeps / name}",
        ]
        jobs += [
            [*common, "env.estimator=exact", "step=tabular_search", f"optimiser={ALL_BUT_EM}"],
            [*common, "env.estimator=exact", "step=fixed", "optimiser=em"],
            [*common, "env.estimator=forward", "step=tabular_set", f"optimiser={ALL_BUT_EM}"],
            [*common, "env.estimator=forward", "step=fixed", "optimiser=em"],
        ]
    return jobs


def _sweep(scale: dict, experiment: str, directory: Path, *overrides: str) -> list[str]:
    return [
        f"experiment={experiment}",
        *overrides,
        f"seeds.master={scale['master']}",
        "resume=true",
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        f"hydra.sweep.dir={directory}",
    ]


def tetris_sweeps(scale: dict, sweeps: Path) -> list[list[str]]:
    return [
        _sweep(
            scale, f"tetris_{scale['preset']}", sweeps / "tetris", f"optimiser={TETRIS_OPTIMISERS}"
        )
    ]


def preset(experiment: str):
    """The composed config of an experiment preset."""
    from hydra import compose, initialize_config_dir

    from pgn.trainer.cli import CONFIG_DIR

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
        scale,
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
            scale,
            experiment,
            sweeps / "arm",
            f"optimiser={optimiser}",
            f"step.method={choice['method']}",
            f"step.initialisation={choice['initialisation']}",
            *common,
        )
        for optimiser, choice in sorted(choices.items(), key=lambda item: _arm_order(item[0]))
    ]
    return [
        *tuned,
        _sweep(scale, experiment, sweeps / "arm", "optimiser=em", "step=fixed", *common),
    ]


def _arm_order(optimiser: str) -> tuple[int, str]:
    """Approximate Newton and Newton's method first: they stop early, and the claims turn on
    their seconds, which a long run should measure before anything else shares the cores."""
    return (0 if optimiser in ("approximate_newton", "newton") else 1, optimiser)


def nonlinear_grids(scale: dict) -> dict[str, list[float]]:
    """{optimiser: its scales} as the preset's `sweeps` state them (supplement 6.8)."""
    return {
        name: [float(a) for a in grid.alpha]
        for name, grid in preset(f"nonlinear_{scale['preset']}").sweeps.items()
    }


# a tuned scale at its grid's edge may be an artefact of the grid: the grid grows past that edge by
# this factor (x above, / below), every optimiser alike, at most EXTENSIONS times a side
FACTOR, EXTENSIONS = 2.0, 3


def extended(grid: list[float], best: float, original: list[float]) -> list[float]:
    """The scales to add to `grid` (sorted) because `best` lies on its edge: one past that edge,
    unless that edge has already grown EXTENSIONS times beyond `original`; [] when best is inside.
    """
    if best == grid[-1] and grid[-1] < max(original) * FACTOR**EXTENSIONS:
        return [grid[-1] * FACTOR]
    if best == grid[0] and grid[0] > min(original) / FACTOR**EXTENSIONS:
        return [grid[0] / FACTOR]
    return []


def nonlinear_tuning_sweeps(
    scale: dict, sweeps: Path, grids: dict[str, list[float]] | None = None
) -> list[list[str]]:
    """Every optimiser's scales (`grids`, by default the preset's) on the tuning repetitions; an
    optimiser with no scales in `grids` is not swept."""
    experiment = f"nonlinear_{scale['preset']}"
    rows = f"seeds.repetition={preset_rows(experiment)[1]}"
    grids = nonlinear_grids(scale) if grids is None else grids
    return [
        _sweep(
            scale,
            experiment,
            sweeps / "nonlinear",
            f"optimiser={name}",
            f"step={grid.step}",
            "step.alpha=" + ",".join(f"{a:g}" for a in grids[name]),
            rows,
        )
        for name, grid in preset(experiment).sweeps.items()
        if grids.get(name)
    ]


def nonlinear_sweeps(scale: dict, sweeps: Path, best: dict[str, float]) -> list[list[str]]:
    """Each optimiser at its tuned scale, and EM, on the evaluated repetitions."""
    experiment = f"nonlinear_{scale['preset']}"
    rows = f"seeds.repetition={preset_rows(experiment)[0]}"
    tuned = [
        _sweep(
            scale,
            experiment,
            sweeps / "nonlinear",
            f"optimiser={name}",
            f"step={grid.step}",
            f"step.alpha={best[name]:g}",
            rows,
        )
        for name, grid in preset(experiment).sweeps.items()
    ]
    return [
        *tuned,
        _sweep(scale, experiment, sweeps / "nonlinear", "optimiser=em", "step=fixed", rows),
    ]
