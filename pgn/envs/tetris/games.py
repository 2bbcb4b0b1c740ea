"""Batched Tetris games: the Python face of the numba kernel."""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, fields
from functools import lru_cache

import numba
import numpy as np
import torch

from pgn.envs.tetris import kernel
from pgn.envs.tetris.board import column_heights, grid_to_rows
from pgn.envs.tetris.pieces import placement_table

FEATURE_SETS = {"bertsekas": kernel.BERTSEKAS, "dellacherie": kernel.DELLACHERIE, "all": kernel.ALL}
MODES = {"greedy": kernel.GREEDY, "gibbs": kernel.GIBBS}  # traces: pgn.estimators.tetris_traces
OVERFLOW = {"illegal": kernel.ILLEGAL, "zero": kernel.ZERO, "rated": kernel.RATED}


def n_features(feature_set: str, width: int) -> int:
    """How many features `feature_set` has on a board `width` wide."""
    counts = {"bertsekas": 2 * width + 1, "dellacherie": 6, "all": 2 * width + 7}
    if feature_set not in counts:
        raise ValueError(
            f"tetris: feature_set must be one of {sorted(counts)}, got {feature_set!r}"
        )
    return counts[feature_set]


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
    """Outcome of a batch: lines, placements, afterstates evaluated, capped (G,); for traced games
    (pgn.estimators.tetris_traces) the per-game Algorithm 1 accumulators grad (G, d), h2, fisher
    and H1' h1 (G, d, d), else empty (0, d), (0, d, d); the placement-table slot of each game's
    first `record` placements, slots (G, record) (-1 after the game's end)."""

    lines: np.ndarray
    placements: np.ndarray
    evaluated: np.ndarray
    capped: np.ndarray
    grad: np.ndarray
    h2: np.ndarray
    fisher: np.ndarray
    h1: np.ndarray
    slots: np.ndarray

    @staticmethod
    def joined(parts: list[Games]) -> Games:
        """The batches `parts` (of consecutive games) as one, in order."""
        return Games(*(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(Games)))


@contextmanager
def numba_threads(threads: int):
    """Run the kernel on `threads` threads; numba's OpenMP layer shares its thread count with
    torch's, so torch's is restored afterwards."""
    torch_threads = torch.get_num_threads()
    numba.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(torch_threads)


def checked_rules(weights, seeds, feature_set: str, width: int, height: int):
    """The arguments every game loop takes, checked with errors that name the bad value:
    (weights (d,) float64, seeds (G, 2) uint64, the feature set's code, the placement table)."""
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
    return weights, seeds, FEATURE_SETS[feature_set], _table(width)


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
    reward_weight: float = 0.0,
    overflow: str = "illegal",
    record: int = 0,
) -> Games:
    """Play one game per row of `seeds` (from game_seeds) with the given weights (d,), greedy or
    Gibbs (Gibbs games with Algorithm 1's traces: pgn.estimators.tetris_traces.play_traced).

    A placement scores reward_weight x (lines cleared) + weights . features (kernel docstring);
    `overflow` rates a placement that sticks out above the top: "illegal", "zero" or "rated" by its
    features. The Gibbs policy is exp(weights . features) over legal slots, so it takes
    neither."""
    if mode == "traces":
        raise ValueError(
            "tetris: traced games are the estimator's: pgn.estimators.tetris_traces.play_traced"
        )
    if mode not in MODES:
        raise ValueError(f"tetris: mode must be one of {sorted(MODES)}, got {mode!r}")
    if overflow not in OVERFLOW:
        raise ValueError(f"tetris: overflow must be one of {sorted(OVERFLOW)}, got {overflow!r}")
    if mode != "greedy" and (overflow != "illegal" or reward_weight != 0.0):
        raise ValueError(
            f"tetris: mode {mode!r} plays the Gibbs policy, which has no reward term or "
            f"overflow rating (got reward_weight={reward_weight}, overflow={overflow!r})"
        )
    weights, seeds, feature_code, table = checked_rules(weights, seeds, feature_set, width, height)
    with numba_threads(threads):
        lines, placements, evaluated, capped, slots = kernel.play_games(
            seeds,
            weights,
            height,
            width,
            feature_code,
            table,
            MODES[mode],
            max_placements,
            float(reward_weight),
            OVERFLOW[overflow],
            int(record),
        )
    d = weights.shape[0]
    empty = np.zeros((0, d)), np.zeros((0, d, d))
    return Games(lines, placements, evaluated, capped, empty[0], *[empty[1]] * 3, slots)


def kernel_features(grids, pieces, feature_set: str = "dellacherie") -> np.ndarray:
    """The kernel's features of every placement of pieces (B,) on grids (B, H, W) bool (row 0 at
    the bottom): (B, A, d) float64, zeros where a slot is illegal; what the compiled games score,
    for comparing with the numpy definitions in pgn.envs.tetris.board."""
    grids, pieces = np.asarray(grids, bool), np.asarray(pieces, np.int64)
    B, H, W = grids.shape
    weights, _, code, table = checked_rules(
        np.ones(n_features(feature_set, W)), np.zeros((0, 2)), feature_set, W, H
    )
    A, d = int(max(table[1])), weights.shape[0]
    out = np.zeros((B, A, d))
    for b in range(B):
        rows = np.zeros(H + 4, np.int64)
        rows[:H] = grid_to_rows(grids[b][None])[0]
        phi, legal = np.zeros((A, d)), np.zeros(A, np.bool_)
        scratch = [np.zeros(H + 4, np.int64), np.zeros(W, np.int64)]
        per_slot = [np.zeros(A), legal, np.zeros(A, np.bool_), *[np.zeros(A, np.int64)] * 2]
        heights = column_heights(grids[b]).astype(np.int64)
        n = kernel.evaluate_afterstates(rows, heights, int(grids[b].sum()), int(pieces[b]), H, W,
                                        code, table, weights, 0.0, kernel.ILLEGAL, *scratch, phi,
                                        *per_slot)  # fmt: skip
        out[b, :n] = np.where(legal[:n, None], phi[:n], 0.0)
    return out
