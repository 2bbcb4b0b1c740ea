"""Tetris: the research game of Thiery & Scherrer's MDPTetris, batched and compiled.

Rules. A board is `width` x `height` (default 10 x 20) cells. The seven tetrominoes are drawn
i.i.d. uniformly. A placement is (distinct orientation, leftmost column): the piece is dropped
straight down (no sliding or spinning under overhangs), so there are at most 34 placements on 10
columns (O 9, I/S/Z 17, T/L/J 34; 162 in all). Full rows are removed and the reward is the number
of lines the placement cleared. A placement whose landed piece sticks out above the top row is
illegal (MDPTetris: no line is cleared after an overflow, and the game is over); the game ends when
the current piece has no legal placement. Differences from MDPTetris: the overflowing final drop
is not counted as a placement here (MDPTetris counts it); the piece order of our tables and the
random streams differ, so games are not the same games as MDPTetris's.

Pieces and action noise of game g come from two splitmix64 streams seeded by game_seeds(seed)[g],
so a game's outcome depends only on (seed, g) and the weights.

Features. `bertsekas_features` (the paper's, default): column heights (W), |h_k - h_{k+1}| (W - 1),
maximum height, holes (empty cells with a filled cell above in the same column): 2W + 1 features,
no constant (it cancels in a softmax and makes H2 and the Fisher singular).
`dellacherie_features` (Dellacherie's six, beyond the paper), for a placement landing its bottom
row at row y (0-based) with piece height h:
    landing height      y + (h + 1) / 2, the piece's mid-height in 1-based rows
    eroded piece cells  lines cleared x cells of the piece inside the cleared lines
    row transitions     filled/empty changes along each of the H rows, the side walls counting
                        as filled (an empty row counts 2)
    column transitions  filled/empty changes up each column, the floor counting as filled and
                        the space above the top row as empty (an empty column counts 1)
    holes               empty cells with a filled cell anywhere above in the column
    cumulative wells    over every well cell (an empty cell whose left and right neighbours, or
                        walls, are filled): 1 + the number of consecutive empty cells directly
                        below it, well cells or not
These are MDPTetris's definitions (its documentation); `kernel_features` gives the compiled
kernel's values of every placement, which tests hold equal to `dellacherie_features`.
"""

from pgn.envs.tetris.board import (
    afterstates,
    bertsekas_features,
    dellacherie_features,
    grid_to_rows,
    replay,
    rows_to_grid,
)
from pgn.envs.tetris.games import Games, game_seeds, kernel_features, n_features, play
from pgn.envs.tetris.pieces import NAMES, placement_table

__all__ = [
    "NAMES",
    "Games",
    "afterstates",
    "bertsekas_features",
    "dellacherie_features",
    "game_seeds",
    "grid_to_rows",
    "kernel_features",
    "n_features",
    "placement_table",
    "play",
    "replay",
    "rows_to_grid",
]
