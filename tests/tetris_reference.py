"""A plain one-board Tetris game in Python, built only on the numpy reference functions
(afterstates, bertsekas_features) and a Python splitmix64: what the numba kernel must match."""

from __future__ import annotations

import numpy as np

from pgn.envs.tetris import afterstates, bertsekas_features, dellacherie_features, placement_table

MASK = (1 << 64) - 1


class SplitMix64:
    def __init__(self, seed: int):
        self.state = int(seed) & MASK

    def next(self) -> int:
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        return z ^ (z >> 31)

    def piece(self) -> int:
        return ((self.next() >> 32) * 7) >> 32

    def uniform(self) -> float:
        return (self.next() >> 11) * 2.0**-53


def play_reference(
    weights, seeds, mode: str, width=10, height=20, record=None, features="bertsekas"
):
    """One game. Returns (lines, placements). With a list `record`, appends per step
    (phi (n, d), legal (n,), chosen, reward, board_was_empty)."""
    table = placement_table(width)
    pieces, noise = SplitMix64(seeds[0]), SplitMix64(seeds[1])
    grid = np.zeros((height, width), bool)
    lines = placements = 0
    while True:
        piece = pieces.piece()
        n = table.count[piece]
        after, cleared, legal = (x[0, :n].numpy() for x in afterstates(grid[None], [piece]))
        if not legal.any():
            return lines, placements
        if features == "bertsekas":
            phi = bertsekas_features(after).numpy()
        else:
            phi = dellacherie_features(grid[None], [piece])[0, :n].numpy()
        scores = np.array([sum_in_order(weights, row) for row in phi])
        if mode == "greedy":
            chosen = max((k for k in range(n) if legal[k]), key=lambda k: (scores[k], -k))
        else:
            best = max(scores[k] for k in range(n) if legal[k])
            probs = np.array(
                [
                    np.exp(scores[k] - best) if legal[k] and scores[k] - best > -40 else 0.0
                    for k in range(n)
                ]
            )
            probs = probs / probs.sum()
            u = noise.uniform()
            chosen = max(k for k in range(n) if probs[k] > 0)
            acc = 0.0
            for k in range(n):
                if probs[k] > 0:
                    acc += probs[k]
                    if u < acc:
                        chosen = k
                        break
        if record is not None:
            record.append((phi, legal, chosen, int(cleared[chosen]), not grid.any()))
        grid = after[chosen]
        lines += int(cleared[chosen])
        placements += 1


def sum_in_order(weights, row) -> float:
    total = 0.0
    for w, x in zip(weights, row, strict=True):
        total += w * x
    return total
