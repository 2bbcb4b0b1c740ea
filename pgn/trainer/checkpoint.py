"""Atomic checkpoints: a run killed at any moment leaves the last complete checkpoint intact."""

from __future__ import annotations

import os
from pathlib import Path

import torch

from pgn.trainer.config import RunError


def save_checkpoint(path: Path, state: dict) -> None:
    """Write `state` to `path` via a temporary file, fsync and an atomic rename."""
    temporary = path.with_name(path.name + ".tmp")
    with open(temporary, "wb") as handle:
        torch.save(state, handle)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)


class CheckpointError(RunError):
    """A checkpoint that cannot be read; the message names the file and the ways out."""


REQUIRED = ("identity", "iteration", "params", "last_row")  # what every pgn checkpoint holds


def load_checkpoint(path: Path) -> dict:
    """The state saved at `path` (tensors and plain values only: weights_only), checked to hold
    a pgn run's state."""
    try:
        state = torch.load(path, weights_only=True)
    except Exception as error:  # truncated, overwritten or empty: torch raises many kinds
        reason = str(error).strip().splitlines()[0][:120] if str(error).strip() else "empty file"
        raise CheckpointError(_damaged(path, f"{type(error).__name__}: {reason}")) from None
    missing = [key for key in REQUIRED if not isinstance(state, dict) or key not in state]
    if missing:
        raise CheckpointError(_damaged(path, f"no {', '.join(missing)}: not a pgn run's state"))
    return state


def _damaged(path: Path, reason: str) -> str:
    return (
        f"checkpoint: {path} is damaged and cannot be read ({reason}); to train, start the run "
        f"afresh in a new directory (hydra.run.dir=...), or delete {path.parent} to start it "
        "there again"
    )
