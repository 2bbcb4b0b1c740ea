"""Where a run came from: resolved config, git commit and dirty flag, package versions."""

from __future__ import annotations

import functools
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path

PACKAGES = (
    "pgn",
    "torch",
    "numpy",
    "scipy",
    "numba",
    "hydra-core",
    "omegaconf",
    "tensorboard",
    "matplotlib",
)


def _git(*args: str) -> str | None:
    try:
        done = subprocess.run(
            ["git", *args],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def provenance(resolved_config: dict) -> dict:
    return {"config": resolved_config, **_process(), "command": sys.argv}


@functools.cache
def _process() -> dict:
    """What is the same for every run of this process (a lanes job writes it once per lane)."""
    status = _git("status", "--porcelain", "--untracked-files=no")
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {
        "git_commit": _git("rev-parse", "HEAD"),
        "git_dirty": None if status is None else bool(status),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "packages": versions,
    }


def as_markdown(record: dict) -> str:
    """The provenance as a TensorBoard text-tab entry."""
    lines = [
        f"- git commit: `{record['git_commit']}` (dirty: {record['git_dirty']})",
        f"- python {record['python']} on {record['platform']}",
        "- packages: " + ", ".join(f"{k} {v}" for k, v in record["packages"].items()),
        f"- command: `{' '.join(record['command'])}`",
    ]
    return "\n".join(lines)
