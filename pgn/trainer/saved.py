"""Commands on saved runs, for the `pgn` CLI:

pgn evaluate RUN_DIR [--episodes N] [--seed S] [--json FILE]
    the run's final parameters (its latest checkpoint if unfinished) on fresh seeds: mean and
    standard error, and the exact objective where the task has one
pgn export RUN_OR_SWEEP_DIR --csv FILE
    every history under the directory as one tidy table: a row per run and iteration, the
    run's identifying config keys beside the row's scalars
pgn compare RUN_A RUN_B
    whether two runs hold the same numbers: config.yaml, and history.jsonl and summary.json
    without their timings (time/*, seconds); exit 0 if so, 1 with the first difference if not.
    Same seed, same machine: two runs, or a run and its resumed twin, compare equal. The
    timings, provenance.json (time, host) and checkpoint.pt (it holds the seconds) differ.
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
from omegaconf.errors import OmegaConfBaseException
from yaml import YAMLError

from pgn.core.seeds import SeedPlan
from pgn.tasks import TaskContext, build_task
from pgn.tasks.registry import environment
from pgn.trainer.arguments import at_least, output_file, seed
from pgn.trainer.checkpoint import load_checkpoint
from pgn.trainer.config import (
    RunError,
    flat_keys,
    identity_rules,
    validate,
    without_other_components_keys,
)
from pgn.trainer.run_dir import history_rows

# the config keys that tell runs apart in a table (where the run's config has them)
IDENTITY = ("env.name", "env.estimator", "env.noise", "optimiser.name", "step.name", "step.method",
            "step.initialisation", "step.alpha", "step.tolerance", "seeds.master",
            "seeds.repetition")  # fmt: skip


_ABSENT = object()


def saved_config(run_dir: Path):
    """The config a run saved, or a RunError that says what is wrong with the directory. A key
    added after the run was written gets the value that reproduces it (identity_rules)."""
    if not run_dir.is_dir():
        raise RunError(f"{run_dir} does not exist or is not a directory")
    saved = run_dir / "config.yaml"
    if not saved.exists():
        raise RunError(f"{run_dir} holds no config.yaml: not a pgn run directory")
    try:
        cfg = without_other_components_keys(OmegaConf.load(saved))
        for key, value in identity_rules(cfg)[1].items():
            if OmegaConf.select(cfg, key, default=_ABSENT) is _ABSENT:
                OmegaConf.update(cfg, key, value, force_add=True)
        return cfg
    except (YAMLError, OmegaConfBaseException) as error:
        reason = str(error).strip().splitlines()[0]
        raise RunError(f"{saved} is damaged: it does not parse as a config ({reason})") from None


def read_json(path: Path):
    """A JSON file pgn wrote, or a RunError naming it."""
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise RunError(f"{path} is damaged: it does not parse as JSON ({error})") from None


def saved_params(run_dir: Path) -> tuple[str, torch.Tensor, int]:
    """(which, params (d,), iteration): the final parameters, or the latest checkpoint's."""
    summary = run_dir / "summary.json"
    if summary.exists():
        state = read_json(summary)
        try:
            params = torch.tensor(state["params"], dtype=torch.float64)
            which, iteration = "final", int(state["iterations"])
        except (KeyError, TypeError, ValueError) as error:
            raise RunError(
                f"{summary} is damaged: no valid params or iterations ({error})"
            ) from None
    elif (run_dir / "checkpoint.pt").exists():
        state = load_checkpoint(run_dir / "checkpoint.pt")
        which, params, iteration = "latest checkpoint", state["params"], state["iteration"]
        summary = run_dir / "checkpoint.pt"
    else:
        raise RunError(
            f"{run_dir} holds neither summary.json nor checkpoint.pt: nothing to evaluate"
        )
    if params.ndim != 1 or not torch.isfinite(params).all():
        raise RunError(f"{summary}: its parameters are not a vector of finite numbers ({params})")
    return which, params, iteration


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
    if params.shape != task.initial.shape:
        raise RunError(
            f"{run_dir}: its parameters have length {len(params)}, but its config's policy has "
            f"{len(task.initial)}: the saved files do not belong together"
        )
    result = {"run": str(run_dir), "parameters": which, "iteration": iteration}
    checkpoint = run_dir / "checkpoint.pt"
    if task.restore is not None and checkpoint.exists():  # its normalisations' moments, frozen
        saved = load_checkpoint(checkpoint).get("task")
        if saved is not None:
            task.restore(saved)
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
        plain = ""
        if "undiscounted_return" in result:  # what libraries compare: the return as given
            plain = (f"; undiscounted return {result['undiscounted_return']:.6g} ± "
                     f"{result['undiscounted_return_stderr']:.3g}")  # fmt: skip
        return (
            f"{where}: objective {result['objective']:.6g} ± {error:.3g} (s.e., "
            f"{result['episodes']} episodes, seed {result['seed']}){plain}"
        )
    return f"{where}: exact objective {result['exact_objective']:.6g}"


def export(root: Path, destination: Path) -> int:
    """Write every history under `root` to `destination` as CSV; returns the number of rows."""
    if not root.is_dir():
        raise RunError(f"{root} does not exist or is not a directory")
    rows = []
    for history in sorted(root.rglob("history.jsonl")):
        flat = flat_keys(OmegaConf.to_container(saved_config(history.parent), resolve=True))
        keys = {key: flat.get(key) for key in IDENTITY if key in flat}
        for row in history_rows(history):
            row = {k: v for k, v in row.items() if k != "params"}
            rows.append({"run": str(history.parent.relative_to(root)), **keys, **row})
    if not rows:
        raise RunError(f"no history.jsonl under {root}")
    columns = list(dict.fromkeys(k for row in rows for k in row))
    with open(destination, "w", newline="") as handle:
        writer = csv.DictWriter(handle, columns)
        writer.writeheader()
        writer.writerows(rows)
    return len(rows)


def _untimed(value):
    """A history row or summary without its timings."""
    if isinstance(value, dict):
        return {k: v for k, v in value.items() if not k.startswith("time/") and k != "seconds"}
    return value


def compare(a: Path, b: Path) -> str | None:
    """The first difference between two runs' numbers (module docstring), or None."""
    for run in (a, b):
        saved_config(run)
    if (a / "config.yaml").read_text() != (b / "config.yaml").read_text():
        return "config.yaml differs"
    for name in ("history.jsonl", "summary.json"):
        present = [(run / name).exists() for run in (a, b)]
        if present != [True, True]:
            if any(present):
                return f"{name} is in only one of them"
            continue
        if name == "summary.json":
            left, right = ([_untimed(read_json(run / name))] for run in (a, b))
        else:
            left, right = ([_untimed(r) for r in history_rows(run / name)] for run in (a, b))
        for number, (x, y) in enumerate(zip(left, right, strict=False), 1):
            if x != y:
                key = next(k for k in sorted(x.keys() | y.keys()) if x.get(k) != y.get(k))
                return f"{name}, entry {number}: {key} is {x.get(key)!r} against {y.get(key)!r}"
        if len(left) != len(right):
            return f"{name} has {len(left)} rows against {len(right)}"
    return None


def main(command: str, args: list[str]) -> int:
    """`pgn evaluate ...`, `pgn export ...` or `pgn compare ...`; returns the exit code."""
    parser = argparse.ArgumentParser(prog=f"pgn {command}", description=__doc__.splitlines()[0])
    if command == "evaluate":
        parser.add_argument("run_dir", type=Path)
        parser.add_argument("--episodes", type=at_least(2), default=None)
        parser.add_argument("--seed", type=seed, default=None)
        parser.add_argument("--json", type=output_file, help="also write the result here")
    elif command == "export":
        parser.add_argument("root", type=Path)
        parser.add_argument("--csv", type=output_file, required=True)
    else:
        parser.add_argument("run_a", type=Path)
        parser.add_argument("run_b", type=Path)
    try:
        options = parser.parse_args(args)
    except SystemExit as done:  # argparse named the bad argument (exit 2), or printed --help
        return int(done.code or 0)
    try:
        if command == "evaluate":
            result = evaluate(options.run_dir, options.episodes, options.seed)
            print(_line(result))
            if options.json is not None:
                options.json.write_text(json.dumps(result, indent=1))
        elif command == "export":
            count = export(options.root, options.csv)
            print(f"pgn: {count} rows from {options.root} written to {options.csv}")
        else:
            difference = compare(options.run_a, options.run_b)
            if difference is not None:
                print(f"pgn: {options.run_a} and {options.run_b} differ: {difference}")
                return 1
            print(f"pgn: {options.run_a} and {options.run_b} hold the same numbers (timings aside)")
    except RunError as error:
        print(f"pgn: {command}: {error}", file=sys.stderr)
        return 2
    return 0
