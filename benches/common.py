"""Timing helpers: median of interleaved repetitions, reported as a rate and a ratio."""

from __future__ import annotations

import platform
import statistics
import time
from collections.abc import Callable


def interleaved(cases: dict[str, Callable[[], object]], repeats: int = 5) -> dict[str, float]:
    """Median seconds of each case, the cases run in turn `repeats` times (after one warm-up),
    so that a noisy neighbour slows them alike."""
    for run in cases.values():
        run()
    seconds = {name: [] for name in cases}
    for _ in range(repeats):
        for name, run in cases.items():
            start = time.perf_counter()
            run()
            seconds[name].append(time.perf_counter() - start)
    return {name: statistics.median(values) for name, values in seconds.items()}


def machine() -> str:
    import torch

    return (
        f"{platform.processor() or platform.machine()}, {platform.python_version()}, "
        f"torch {torch.__version__}, {torch.get_num_threads()} thread(s)"
    )
