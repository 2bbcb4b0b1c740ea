"""Aggregate a nonlinear-system sweep (supplement 6.8): each optimiser's step-size scale, chosen
on the tuning repetitions (the last `seeds.tuning` rows of the seed matrices), its final U on the
other repetitions at that scale, U against iteration there (mean and standard error), and the
landscape of U over w in [0, 60] x [-8, 0], estimated on a grid with common random numbers (one
seed for every grid point), with each optimiser's path (its first evaluated repetition) on it.

    python -m pgn.experiments.nonlinear SWEEP_DIR OUT_PREFIX [--grid 25x17] [--trajectories 100]
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from pgn.core.standard_error import mean_and_stderr
from pgn.experiments.runs import OPTIMISERS, load_runs, publish, save
from pgn.tasks.nonlinear import NonlinearEnvConfig
from pgn.tasks.nonlinear import task as nonlinear_task
from pgn.tasks.task import TaskContext


def scale(run) -> float:
    """The run's step-size scale (EM's fixed whole M-step counts as 1)."""
    return run["alpha"] if run["step"] != "fixed" else 1.0


# what the report and the claims read of a run: its record (pgn.experiments.run_data)
COLUMNS = ("optimiser", "step", "alpha", "repetition", "master", "tuning", "added", "objective")


def finished(sweep: Path) -> list[dict]:
    """The finished runs under `sweep`, each with its record's columns: alpha (its scale), tuning
    (on one of the last seeds.tuning rows?), added (a scale past its preset's grid?) and its final
    U on fresh trajectories (objective)."""
    runs = [r for r in load_runs(sweep) if r["summary"] is not None]
    for run in runs:
        seeds, grid = run["config"]["seeds"], run["config"].get("sweeps", {}).get(run["optimiser"])
        run["alpha"] = scale(run)
        run["master"] = seeds["master"]
        run["tuning"] = run["repetition"] >= seeds["n_experiments"] - seeds.get("tuning", 0)
        run["added"] = grid is not None and run["alpha"] not in [float(a) for a in grid["alpha"]]
        run["objective"] = run["summary"]["objective"]
    return runs


def records(runs: list[dict]) -> list[dict]:
    """`finished`'s runs as records: COLUMNS only, all the report's table and the claims read."""
    return [{c: run[c] for c in COLUMNS} for run in runs]


def by_scale(runs):
    """{optimiser: {alpha: [runs]}} in the canonical optimiser order."""
    table = defaultdict(lambda: defaultdict(list))
    for run in runs:
        table[run["optimiser"]][run["alpha"]].append(run)
    order = {name: i for i, name in enumerate(OPTIMISERS)}
    return dict(sorted(table.items(), key=lambda kv: order.get(kv[0], 99)))


def _final(group) -> np.ndarray:
    return np.array([g["objective"] for g in group])


def split(runs) -> tuple[list, list]:
    """(tuning runs, evaluated runs); with no tuning rows, every run is both (the scale is then
    chosen on the runs it is reported on, which favours it: the table says so)."""
    tuning = [r for r in runs if r["tuning"]]
    evaluated = [r for r in runs if not r["tuning"]]
    return (tuning, evaluated) if tuning else (runs, runs)


def best_scales(runs) -> dict[str, float]:
    """Each optimiser's scale with the highest mean final U on the tuning runs."""
    tuning, _ = split(runs)
    return {
        name: max(scales, key=lambda a: _final(scales[a]).mean())
        for name, scales in by_scale(tuning).items()
    }


def _mean_se(final) -> str:
    mean, se = mean_and_stderr(final)
    return f"{mean:.2f} ± {se:.2f}"


def table(runs) -> str:
    tuning, evaluated = split(runs)
    best = best_scales(runs)
    own = " (the same repetitions: biased)" if tuning is evaluated else ""
    lines = [
        f"Tuning{own}: every scale on {len({r['repetition'] for r in tuning})} repetitions; "
        "a scale marked (added) lies past the preset's grid, grown there because the best scale "
        "lay on the grid's edge (pgn.experiments.sweeps.extended).",
        "",
        "| optimiser | step rule | alpha | repetitions | final U (mean ± s.e., fresh runs) |",
        "|---|---|---|---|---|",
    ]
    for name, scales in by_scale(tuning).items():
        for alpha in sorted(scales):
            mark = " **best**" if alpha == best[name] else ""
            mark += " (added)" if scales[alpha][0]["added"] else ""
            lines.append(
                f"| {name} | {scales[alpha][0]['step']} | {alpha:g}{mark} | "
                f"{len(scales[alpha])} | {_mean_se(_final(scales[alpha]))} |"
            )
    lines += [
        "",
        f"Evaluation: each optimiser at its tuned scale on "
        f"{len({r['repetition'] for r in evaluated})} other repetitions.",
        "",
        "| optimiser | alpha | repetitions | final U (mean ± s.e., fresh runs) |",
        "|---|---|---|---|",
    ]
    for name, group in chosen(runs).items():
        alpha, final = group[0]["alpha"], _mean_se(_final(group))
        lines.append(f"| {name} | {alpha:g} | {len(group)} | {final} |")
    return "\n".join(lines) + "\n"


def chosen(runs) -> dict[str, list]:
    """{optimiser: its evaluated runs at its tuned scale}."""
    _, evaluated = split(runs)
    grouped = by_scale(evaluated)
    # an optimiser with one scale and no tuning runs (EM's fixed step) is taken at that scale
    untuned = {name: next(iter(s)) for name, s in grouped.items() if len(s) == 1}
    best = {**untuned, **best_scales(runs)}
    return {
        name: grouped[name][alpha] for name, alpha in best.items() if alpha in grouped.get(name, {})
    }


def landscape(env: NonlinearEnvConfig, grid: tuple[int, int], trajectories: int, seed: int):
    """U on a grid over [w_low, w_high]: (w1 (n1,), w2 (n2,), U (n2, n1)), one seed for all."""
    task_env = NonlinearEnvConfig(**{**vars(env), "final_trajectories": trajectories})
    evaluate = nonlinear_task(task_env, TaskContext(0, 0)).final
    w1 = np.linspace(env.w_low[0], env.w_high[0], grid[0])
    w2 = np.linspace(env.w_low[1], env.w_high[1], grid[1])
    values = np.array(
        [[evaluate(torch.tensor([a, b], dtype=torch.float64), seed)["objective"] for a in w1]
         for b in w2]
    )  # fmt: skip
    return w1, w2, values


def figures(runs, prefix: Path, grid, trajectories) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    picked = chosen(runs)
    fig, axis = plt.subplots(figsize=(7, 4.2))
    for name, group in picked.items():
        length = min(len(g["estimate"]) for g in group)
        curves = np.stack([g["estimate"][1:length] for g in group])
        mean, se = mean_and_stderr(curves, single=0.0)
        steps = np.arange(length - 1)
        (line,) = axis.plot(steps, mean, label=f"{name} (alpha {group[0]['alpha']:g})")
        axis.fill_between(steps, mean - se, mean + se, color=line.get_color(), alpha=0.2)
    axis.set_xlabel("iteration")
    axis.set_ylabel("U (50-trajectory estimate): mean ± s.e.")
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    save(fig, prefix.with_suffix(".png"))

    config = OmegaConf.load(Path(runs[0]["path"]) / "config.yaml")
    env = NonlinearEnvConfig(**OmegaConf.to_container(config.env))
    w1, w2, values = landscape(env, grid, trajectories, seed=12345)
    fig, axis = plt.subplots(figsize=(7, 4.6))
    image = axis.contourf(w1, w2, values, levels=20, cmap="viridis")
    fig.colorbar(image, ax=axis, label="U (common random numbers)")
    for name, group in picked.items():
        path = np.array([p for p in min(group, key=lambda g: g["repetition"])["params"]])
        axis.plot(path[:, 0], path[:, 1], ".-", markersize=3, label=name)
    axis.set_xlabel("w1 (position gain)")
    axis.set_ylabel("w2 (velocity gain)")
    axis.legend(fontsize=8)
    save(fig, prefix.parent / (prefix.name + "_landscape.png"))


def report(sweep: Path, prefix: Path, grid=(25, 17), trajectories=100) -> str:
    runs = finished(sweep)
    if not runs:
        raise SystemExit(f"pgn.experiments.nonlinear: no finished runs under {sweep}")
    return publish(
        prefix,
        "Nonlinear system",
        lambda path: figures(runs, prefix, grid, trajectories),
        table(runs),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep", type=Path)
    parser.add_argument("prefix", type=Path)
    parser.add_argument("--grid", default="25x17")
    parser.add_argument("--trajectories", type=int, default=100)
    args = parser.parse_args()
    grid = tuple(int(x) for x in args.grid.split("x"))
    print(report(args.sweep, args.prefix, grid, args.trajectories))


if __name__ == "__main__":
    main()
