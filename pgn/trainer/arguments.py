"""Argument types the command-line tools share: argparse rejects a bad value with a message that
names it (exit 2) before any work starts."""

from __future__ import annotations

import argparse
from pathlib import Path

SEED_LIMIT = 2**63  # seeds are int64 (pgn.core.seeds, numba's game seeds)


def seed(text: str) -> int:
    """A seed in [0, 2^63)."""
    value = _integer(text)
    if not 0 <= value < SEED_LIMIT:
        raise argparse.ArgumentTypeError(f"{text} is not a seed: it must lie in [0, 2^63)")
    return value


def at_least(low: int):
    """An integer type that is >= low."""

    def parse(text: str) -> int:
        value = _integer(text)
        if value < low:
            raise argparse.ArgumentTypeError(f"{text} is invalid: it must be >= {low}")
        return value

    parse.__name__ = f"integer >= {low}"
    return parse


def non_negative(text: str) -> float:
    """A finite real number >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"{text} is invalid: it must be finite and >= 0")
    return value


def output_file(text: str) -> Path:
    """A file path that can be written: tried by opening it to append (which changes no byte of
    a file already there; one created by the try is removed again)."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a directory, not a file to write")
    existed = path.exists()
    try:
        with open(path, "a"):
            pass
    except OSError as error:
        raise argparse.ArgumentTypeError(f"{text} cannot be written ({error.strerror})") from None
    if not existed:
        path.unlink()
    return path


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
