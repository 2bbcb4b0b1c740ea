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


def code() -> dict:
    """The code this process runs: {"commit": SHA or None, "dirty": bool or None (tracked
    files changed since the commit)}, for a run's or a peer's record."""
    return {"commit": _process()["git_commit"], "dirty": _process()["git_dirty"]}


def with_resumption(record: dict, iteration: int) -> dict:
    """The provenance record of a run resumed at `iteration` by this process: its "resumed" list
    gains this process's commit and dirty flag, so a run whose iterations came from more than
    one version of the code says so."""
    entry = {"iteration": iteration, **code(), "command": sys.argv}
    return {**record, "resumed": [*record.get("resumed", []), entry]}


def codes(record: dict) -> dict:
    """A run's code over all its invocations, from its provenance record: {"commit": the first
    invocation's SHA, "dirty": any invocation dirty, "commits": the distinct SHAs in order}."""
    invocations = [{"commit": record.get("git_commit"), "dirty": record.get("git_dirty")},
                   *record.get("resumed", [])]  # fmt: skip
    commits = list(dict.fromkeys(entry["commit"] for entry in invocations))
    dirty = any(entry["dirty"] for entry in invocations) if invocations else None
    return {"commit": commits[0], "dirty": dirty, "commits": commits}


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
