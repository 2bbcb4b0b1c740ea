"""Batched Tetris games: the Python face of the numba kernel."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numba
import numpy as np
import torch

from pgn.envs.tetris import kernel
from pgn.envs.tetris.pieces import placement_table

FEATURE_SETS = {"bertsekas": kernel.BERTSEKAS, "dellacherie": kernel.DELLACHERIE}
MODES = {"greedy": kernel.GREEDY, "gibbs": kernel.GIBBS, "traces": kernel.TRACES}


def n_features(feature_set: str, width: int) -> int:
    return 2 * width + 1 if feature_set == "bertsekas" else 6


@lru_cache(maxsize=8)
def _table(width: int):
    t = placement_table(width)
    return (t.start, t.count, t.column, t.piece_width, t.piece_height, t.masks, t.bottom, t.top)


def game_seeds(seed: int, n_games: int) -> np.ndarray:
    """(n_games, 2) uint64: game g's (piece, action-noise) seeds, a prefix-stable function of
    (seed, g), so game g is the same game whatever n_games is."""
    words = np.random.SeedSequence(seed).generate_state(2 * n_games, dtype=np.uint64)
    return words.reshape(n_games, 2)


@dataclass(frozen=True)
class Games:
    """Outcome of a batch: lines, placements, afterstates evaluated, capped (G,); in traces mode
    the per-game Algorithm 1 accumulators grad (G, d), h2 (G, d, d), fisher (G, d, d)."""

    lines: np.ndarray
    placements: np.ndarray
    evaluated: np.ndarray
    capped: np.ndarray
    grad: np.ndarray
    h2: np.ndarray
    fisher: np.ndarray


def play(
    weights,
    seeds: np.ndarray,
    *,
    mode: str = "gibbs",
    feature_set: str = "bertsekas",
    width: int = 10,
    height: int = 20,
    max_placements: int = 0,
    threads: int = 1,
) -> Games:
    """Play one game per row of `seeds` (from game_seeds) with the given weights (d,)."""
    if mode not in MODES:
        raise ValueError(f"tetris: mode must be one of {sorted(MODES)}, got {mode!r}")
    if feature_set not in FEATURE_SETS:
        raise ValueError(
            f"tetris: feature_set must be one of {sorted(FEATURE_SETS)}, got {feature_set!r}"
        )
    if not 4 <= height <= 58:
        raise ValueError(f"tetris: board height must lie in [4, 58], got {height}")
    weights = np.ascontiguousarray(np.asarray(weights, dtype=np.float64))
    expected = n_features(feature_set, width)
    if weights.shape != (expected,):
        raise ValueError(
            f"tetris: {feature_set} features on width {width} need {expected} weights, "
            f"got shape {weights.shape}"
        )
    if not np.isfinite(weights).all():
        raise ValueError(f"tetris: weights must be finite, got {weights}")
    seeds = np.ascontiguousarray(seeds, dtype=np.uint64)
    # numba's OpenMP layer shares the thread count with torch's: restore torch's afterwards
    torch_threads = torch.get_num_threads()
    numba.set_num_threads(threads)
    result = kernel.play_games(
        seeds,
        weights,
        height,
        width,
        FEATURE_SETS[feature_set],
        _table(width),
        MODES[mode],
        max_placements,
    )
    torch.set_num_threads(torch_threads)
    return Games(*result)
