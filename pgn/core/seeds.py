"""Every random stream of a run, derived from one master seed (numpy SeedSequence).

The master seed spawns named children in a fixed order, so adding a stream never changes the
others: `direction` and `step_search` give n_experiments x n_iterations seed matrices (row =
repetition, column = iteration), shared by every optimiser because the optimiser is not an input;
`problem`, `init`, `evaluation` (the final policy's fresh games) and `reevaluation` (those of
`pgn evaluate`) give one seed per repetition. A seed becomes a torch.Generator; no global RNG
state is read or written.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

STREAMS = ("direction", "step_search", "problem", "init", "evaluation", "reevaluation")
_MASK = (1 << 63) - 1


def _words(sequence: np.random.SeedSequence, n: int) -> np.ndarray:
    return (sequence.generate_state(n, dtype=np.uint64) & np.uint64(_MASK)).astype(np.int64)


@dataclass(frozen=True)
class SeedPlan:
    master: int
    n_experiments: int
    n_iterations: int

    def __post_init__(self):
        if self.master < 0:
            raise ValueError(f"seeds: master must be >= 0, got {self.master}")
        if self.n_experiments < 1 or self.n_iterations < 1:
            raise ValueError(
                f"seeds: n_experiments and n_iterations must be >= 1, got "
                f"{self.n_experiments} x {self.n_iterations}"
            )

    def _child(self, stream: str) -> np.random.SeedSequence:
        return np.random.SeedSequence(self.master).spawn(len(STREAMS))[STREAMS.index(stream)]

    def matrix(self, stream: str) -> np.ndarray:
        """(n_experiments, n_iterations) int64 seeds of a per-iteration stream. Row i is its own
        SeedSequence, so a longer run or more repetitions keep every seed already drawn."""
        rows = self._child(stream).spawn(self.n_experiments)
        return np.stack([_words(row, self.n_iterations) for row in rows])

    def per_experiment(self, stream: str) -> np.ndarray:
        """(n_experiments,) int64 seeds of a per-repetition stream."""
        return _words(self._child(stream), self.n_experiments)


def generator(seed: int) -> torch.Generator:
    """A fresh CPU torch.Generator seeded with `seed`."""
    g = torch.Generator()
    g.manual_seed(int(seed))
    return g
