"""Atomic checkpoints: a run killed at any moment leaves the last complete checkpoint intact."""

from __future__ import annotations

import os
from pathlib import Path

import torch


def save_checkpoint(path: Path, state: dict) -> None:
    """Write `state` to `path` via a temporary file, fsync and an atomic rename."""
    temporary = path.with_name(path.name + ".tmp")
    with open(temporary, "wb") as handle:
        torch.save(state, handle)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)


def load_checkpoint(path: Path) -> dict:
    return torch.load(path, weights_only=True)
