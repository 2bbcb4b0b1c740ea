"""Commands on saved runs, for the `pgn` CLI:

pgn evaluate RUN_DIR [--episodes N] [--seed S] [--json FILE]
    the run's final parameters (its latest checkpoint if unfinished) on fresh seeds: mean and
    standard error, and the exact objective where the task has one
pgn export RUN_OR_SWEEP_DIR --csv FILE
    every history under the directory as one tidy table: a row per run and iteration, the
    run's identifying config keys beside the row's scalars
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

import torch
from omegaconf import OmegaConf

from pgn.checkpoint import load_checkpoint
from pgn.config import RunError, flat_keys, validate
from pgn.seeds import SeedPlan
from pgn.tasks import TaskContext, build_task
from pgn.tasks.registry import environment

# the config keys that tell runs apart in a table (where the run's config has them)
IDENTITY = ("env.name", "env.estimator", "env.noise", "optimiser.name", "step.name", "step.method",
            "step.initialisation", "step.alpha", "step.tolerance", "seeds.master",
            "seeds.repetition")  # fmt: skip


def saved_config(run_dir: Path):
    saved = run_dir / "config.yaml"
    if not saved.exists():
        raise RunError(f"{run_dir} holds no config.yaml: not a pgn run directory")
    return OmegaConf.load(saved)


def saved_params(run_dir: Path) -> tuple[str, torch.Tensor, int]:
    """(which, params (d,), iteration): the final parameters, or the latest checkpoint's."""
    summary = run_dir / "summary.json"
    if summary.exists():
        state = json.loads(summary.read_text())
        return "final", torch.tensor(state["params"], dtype=torch.float64), state["iterations"]
    if (run_dir / "checkpoint.pt").exists():
        state = load_checkpoint(run_dir / "checkpoint.pt")
        return "latest checkpoint", state["params"], state["iteration"]
    raise RunError(f"{run_dir} holds neither summary.json nor checkpoint.pt: nothing to evaluate")


def evaluate(run_dir: Path, episodes: int | None = None, seed: int | None = None) -> dict:
    """The evaluation of one run's parameters (see the module docstring) as a dict."""
    cfg = saved_config(run_dir)
    if episodes is not None:
        key = getattr(environment(cfg.env.name), "FINAL_SAMPLES", None)
        if key is None:
            raise RunError(f"--episodes: env.name={cfg.env.name} is evaluated exactly, not sampled")
        cfg.env[key] = episodes
    env = validate(cfg)
    which, params, iteration = saved_params(run_dir)
    plan = SeedPlan(cfg.seeds.master, cfg.seeds.n_experiments, cfg.iterations)
    rep = cfg.seeds.repetition
    seeds = int(plan.per_experiment("problem")[rep]), int(plan.per_experiment("init")[rep])
    task = build_task(env, TaskContext(*seeds, policy=cfg.policy))
    result = {"run": str(run_dir), "parameters": which, "iteration": iteration}
    if task.final is not None:
        seed = int(plan.per_experiment("reevaluation")[rep]) if seed is None else seed
        samples = environment(env.name).FINAL_SAMPLES
        result.update(seed=seed, episodes=getattr(env, samples))
        result.update(task.final(params, seed))
    if task.exact is not None:
        result["exact_objective"] = task.exact(params)
    return result


def _line(result: dict) -> str:
    where = f"pgn: {result['run']} ({result['parameters']}, iteration {result['iteration']})"
    if "seed" in result:
        error = next((v for k, v in result.items() if k.endswith("stderr")), math.nan)
        return (
            f"{where}: objective {result['objective']:.6g} ± {error:.3g} (s.e., "
            f"{result['episodes']} episodes, seed {result['seed']})"
        )
    return f"{where}: exact objective {result['exact_objective']:.6g}"


def export(root: Path, destination: Path) -> int:
    """Write every history under `root` to `destination` as CSV; returns the number of rows."""
    rows = []
    for history in sorted(root.rglob("history.jsonl")):
        flat = flat_keys(OmegaConf.to_container(saved_config(history.parent), resolve=True))
        keys = {key: flat.get(key) for key in IDENTITY if key in flat}
        for line in history.read_text().splitlines():
            row = {k: v for k, v in json.loads(line).items() if k != "params"}
            rows.append({"run": str(history.parent.relative_to(root)), **keys, **row})
    if not rows:
        raise RunError(f"no history.jsonl under {root}")
    columns = list(dict.fromkeys(k for row in rows for k in row))
    with open(destination, "w", newline="") as handle:
        writer = csv.DictWriter(handle, columns)
        writer.writeheader()
        writer.writerows(rows)
    return len(rows)


def main(command: str, args: list[str]) -> int:
    """`pgn evaluate ...` or `pgn export ...`; returns the exit code."""
    parser = argparse.ArgumentParser(prog=f"pgn {command}", description=__doc__.splitlines()[0])
    if command == "evaluate":
        parser.add_argument("run_dir", type=Path)
        parser.add_argument("--episodes", type=int, default=None)
        parser.add_argument("--seed", type=int, default=None)
        parser.add_argument("--json", type=Path, default=None, help="also write the result here")
    else:
        parser.add_argument("root", type=Path)
        parser.add_argument("--csv", type=Path, required=True)
    options = parser.parse_args(args)
    try:
        if command == "evaluate":
            result = evaluate(options.run_dir, options.episodes, options.seed)
            print(_line(result))
            if options.json is not None:
                options.json.write_text(json.dumps(result, indent=1))
        else:
            count = export(options.root, options.csv)
            print(f"pgn: {count} rows from {options.root} written to {options.csv}")
    except RunError as error:
        print(f"pgn: {error}", file=sys.stderr)
        return 2
    return 0
