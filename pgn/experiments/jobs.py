"""Running sweeps: a multirun's single jobs and their run directories as Hydra would name them,
run through the `pgn` CLI in one queue (run_jobs) or as one multirun (run_sweep)."""

from __future__ import annotations

import shlex
import subprocess
import sys
from pathlib import Path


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

    from pgn.trainer.cli import CONFIG_DIR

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
