"""Algorithm 1 on Tetris (supplement 6.5-6.6): pgn.estimators.tetris_traces plays N complete games,
each a cycle from s* = the empty board, streaming the traces (memory O(d^2) per game, whatever its
length); this turns the per-game accumulators into Statistics.

Per game: Delta1 = sum_t R_t Phi1_t, Delta2 = sum_t R_t Phi2_t, its H1' analogue sum_t R_t Psi_t
(Psi the trace of score outer products), and Kakade's Fisher sum_t Cov_pi(phi | s_t). Their means
over games estimate, up to the positive factor the paper allows, the gradient, H2 and H1' of the
expected lines per game without the policy's parameters at the empty board
(pgn.estimators.recurrent explains the target); standard errors are over games.
"""

from __future__ import annotations

import numpy as np
import torch

from pgn.core.standard_error import mean_and_stderr
from pgn.core.statistics import Statistics
from pgn.envs.tetris.games import Games


def _effective_size(per_game: torch.Tensor) -> float:
    """Kish's effective sample size of the games' contributions (G, d, d), weighting each game by
    its Frobenius norm: (sum n_g)^2 / sum n_g^2, G when every game weighs the same."""
    norms = torch.linalg.matrix_norm(per_game)
    total = (norms**2).sum()
    return (norms.sum() ** 2 / total).item() if total > 0 else 0.0


def games_statistics(games: Games) -> Statistics:
    per_game = {
        "objective": torch.from_numpy(games.lines.astype(np.float64)),
        "gradient": torch.from_numpy(games.grad),
        "h2": torch.from_numpy(games.h2),
        "fisher": torch.from_numpy(games.fisher),
        "h1": torch.from_numpy(games.h1),
    }
    per_game["d2"] = torch.diagonal(per_game["h2"], dim1=1, dim2=2)
    means, errors = {}, {}
    for key, value in per_game.items():
        means[key], errors[key] = mean_and_stderr(value)
    return Statistics(
        **means,
        stderr=Statistics(**errors),
        samples=int(games.placements.sum()),
        info={
            "games": float(len(games.lines)),
            "placements_per_game": float(games.placements.mean()),
            "capped_games": float(games.capped.sum()),
            "ess_h2": _effective_size(per_game["h2"]),
            "ess_fisher": _effective_size(per_game["fisher"]),
        },
    )
