"""Boolean grids, their bitboard rows, afterstates and board features (plain numpy).

A grid is (B, height, width) bool with row 0 at the bottom; the simulator's internal board is one
int64 bitmask per row (bit c = column c). These functions are the readable definitions that the
numba kernel (pgn.envs.tetris.kernel) is tested against; they are fast enough to inspect boards,
not to play games.
"""

from __future__ import annotations

import numpy as np
import torch

from pgn.envs.tetris.pieces import placement_table

N_DELLACHERIE = 6


def _numpy(value, dtype=None) -> np.ndarray:
    if isinstance(value, torch.Tensor):
        value = value.detach().cpu().numpy()
    return np.asarray(value, dtype=dtype)


def grid_to_rows(grids) -> np.ndarray:
    """(B, H, W) bool -> (B, H) int64 row bitmasks."""
    grids = _numpy(grids, bool)
    weights = 1 << np.arange(grids.shape[-1], dtype=np.int64)
    return (grids.astype(np.int64) * weights).sum(-1)


def rows_to_grid(rows, width: int) -> torch.Tensor:
    """(B, H) int64 row bitmasks -> (B, H, W) bool."""
    rows = _numpy(rows, np.int64)
    return torch.from_numpy((rows[..., None] >> np.arange(width)) & 1 == 1)


def column_heights(grids: np.ndarray) -> np.ndarray:
    """(..., H, W) bool -> (..., W): one past each column's highest filled cell (0 if empty)."""
    levels = np.arange(1, grids.shape[-2] + 1)[:, None]
    return (grids * levels).max(-2)


def bertsekas_features(grids) -> torch.Tensor:
    """Bertsekas-Tsitsiklis features of (..., H, W) grids: (..., 2W + 1) float64, in the order
    column heights h_1..h_W, |h_k - h_{k+1}| (W - 1), max height, holes. A hole is an empty cell
    with a filled cell above it in the same column, so holes = sum_k h_k - filled cells."""
    grids = _numpy(grids, bool)
    heights = column_heights(grids)
    holes = heights.sum(-1) - grids.sum((-2, -1))
    diffs = np.abs(np.diff(heights, axis=-1))
    parts = [heights, diffs, heights.max(-1, keepdims=True), holes[..., None]]
    return torch.from_numpy(np.concatenate(parts, -1).astype(np.float64))


def _transitions(line: np.ndarray) -> int:
    return int(np.count_nonzero(line[1:] != line[:-1]))


def _wells(after: np.ndarray) -> int:
    """Cumulative wells of one grid (H, W): each well cell (empty, its left and right neighbours
    filled, walls counting as filled) adds 1 plus the number of consecutive empty cells directly
    below it, well cells or not."""
    H, W = after.shape
    padded = np.pad(after, ((0, 0), (1, 1)), constant_values=True)
    wells = 0
    for c in range(W):
        for r in range(H):
            if not after[r, c] and padded[r, c] and padded[r, c + 2]:
                below = after[:r, c][::-1]
                wells += 1 + int(np.argmax(below)) if below.any() else 1 + r
    return wells


def _dellacherie(after: np.ndarray, landing: float, eroded: int) -> list[float]:
    """Dellacherie's six features of one afterstate grid (H, W), as MDPTetris defines them
    (pgn.envs.tetris docstring)."""
    H, W = after.shape
    row_transitions = sum(
        _transitions(np.concatenate([[True], after[r], [True]])) for r in range(H)
    )
    column_transitions = sum(
        _transitions(np.concatenate([[True], after[:, c], [False]])) for c in range(W)
    )
    covered = np.maximum.accumulate(after[::-1], axis=0)[::-1]
    holes = int((covered & ~after).sum())
    return [landing, eroded, row_transitions, column_transitions, holes, _wells(after)]


def _place(grid: np.ndarray, table, slot: int):
    """Drop placement `slot` on one (H, W) grid. Returns (after, lines, legal, row, eroded)."""
    H = grid.shape[0]
    heights = column_heights(grid)
    c, w, h = table.column[slot], table.piece_width[slot], table.piece_height[slot]
    row = max(heights[c + j] - table.bottom[slot, j] for j in range(w))
    if row + h > H:
        return grid.copy(), 0, False, row, 0
    after = grid.copy()
    piece = np.zeros_like(grid)
    for r in range(h):
        mask = int(table.masks[slot, r])
        piece[row + r] = (mask >> np.arange(grid.shape[1])) & 1 == 1
    after |= piece
    full = after.all(1)
    eroded = int(full.sum() * piece[full].sum())
    kept = after[~full]
    after = np.concatenate([kept, np.zeros((int(full.sum()), grid.shape[1]), bool)])
    return after, int(full.sum()), True, row, eroded


def afterstates(grids, pieces):
    """Every placement slot of every board: grids (B, H, W) bool, pieces (B,) in 0..6 ->
    (grids_after (B, A, H, W) bool, lines (B, A) int64, legal (B, A) bool), A = 34 on width 10
    (the most slots of any piece). Slots a piece does not have, and placements that stick out
    above the top row, are illegal and keep the board unchanged."""
    grids, pieces = _numpy(grids, bool), _numpy(pieces, np.int64)
    B, H, W = grids.shape
    if pieces.shape != (B,) or pieces.min(initial=0) < 0 or pieces.max(initial=0) > 6:
        raise ValueError(f"afterstates: pieces must be (B,) = ({B},) in 0..6, got {pieces}")
    table = placement_table(W)
    A = table.max_slots
    out = np.repeat(grids[:, None], A, axis=1)
    lines = np.zeros((B, A), np.int64)
    legal = np.zeros((B, A), bool)
    for b in range(B):
        for k in range(table.count[pieces[b]]):
            after, n, ok, _, _ = _place(grids[b], table, table.start[pieces[b]] + k)
            out[b, k], lines[b, k], legal[b, k] = after, n, ok
    return torch.from_numpy(out), torch.from_numpy(lines), torch.from_numpy(legal)


def dellacherie_features(grids, pieces) -> torch.Tensor:
    """Dellacherie's six features of every placement: (B, A, 6) float64 (zeros where illegal)."""
    grids, pieces = _numpy(grids, bool), _numpy(pieces, np.int64)
    B, H, W = grids.shape
    table = placement_table(W)
    out = np.zeros((B, table.max_slots, N_DELLACHERIE))
    for b in range(B):
        for k in range(table.count[pieces[b]]):
            slot = table.start[pieces[b]] + k
            after, _, ok, row, eroded = _place(grids[b], table, slot)
            if ok:
                landing = row + (table.piece_height[slot] + 1) / 2
                out[b, k] = _dellacherie(after, landing, eroded)
    return torch.from_numpy(out)


def replay(slots, width: int, height: int) -> np.ndarray:
    """The boards of a logged game (Games.slots[g]): (P + 1, height, width) bool, the empty board
    then the board after each of its P placements (entries -1 end the log)."""
    table = placement_table(width)
    grids = [np.zeros((height, width), bool)]
    for slot in _numpy(slots, np.int64):
        if slot < 0:
            break
        after, _, ok, _, _ = _place(grids[-1], table, int(slot))
        if not ok:
            raise ValueError(f"replay: slot {slot} overflows board {len(grids) - 1}")
        grids.append(after)
    return np.stack(grids)
