"""Dellacherie's six features as MDPTetris defines them (pgn.envs.tetris docstring), on hand-built
boards that tell each definition from its nearest variant, in the plain reference
(pgn.envs.tetris.board) and in the compiled kernel alike."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pgn.envs.tetris import board, dellacherie_features, kernel
from pgn.envs.tetris.games import kernel_features

PIECE_I = 0
LANDING, ERODED, ROW_T, COLUMN_T, HOLES, WELLS = range(6)


def grid(*rows_from_bottom: str) -> np.ndarray:
    """(H, W) bool from strings like '#.#' (bottom row first)."""
    return np.array([[c == "#" for c in row] for row in rows_from_bottom])


def both(after: np.ndarray) -> list[np.ndarray]:
    """The afterstate features (row transitions .. wells) by the reference and by the kernel."""
    H, W = after.shape
    out = np.zeros(6)
    rows = board.grid_to_rows(after[None])[0]
    kernel._dellacherie(rows, H, W, 0.0, 0, out)
    return [np.array(board._dellacherie(after, 0.0, 0))[2:], out[2:]]


def test_a_well_above_a_covered_cavity_counts_the_empty_cells_below_it():
    # column 1's rows 1-2 are well cells; row 0 below them is empty but no well cell (its right
    # neighbour is the cavity under column 2): 3 + 2 = 5, where counting down from the top of
    # the well alone (1 + 2) or only well cells below (2 + 1) gives 3
    after = grid("#..", "#.#", "#.#", "...")
    for features in both(after):
        row_t, column_t, holes, wells = features
        assert wells == 5
        assert holes == 1  # column 2's row 0, under its own cells
        assert column_t == 1 + 1 + 3 and row_t == 4 * 2


def test_a_cell_in_the_top_row_has_a_transition_above_it():
    # column 0 is filled to the top row: the space above the board counts as empty, so 1 + 1 + 1
    after = grid("##.", "##.", "#..")
    for features in both(after):
        assert features[COLUMN_T - 2] == 3
        assert features[ROW_T - 2] == 3 * 2
        assert features[WELLS - 2] == 2 + 1  # column 2's rows 1 and 0 (right wall filled)


def test_an_empty_board_counts_2_a_row_and_1_a_column():
    for features in both(np.zeros((20, 10), bool)):
        assert list(features) == [40, 10, 0, 0]


def test_eroded_cells_are_lines_times_the_pieces_own_cells_cleared():
    # a vertical I down column 9 clears rows 0-2 with 3 of its 4 cells: 3 x 3 = 9, where lines x 4
    # gives 12 and either count alone 3; its top cell is left alone on row 0
    start = np.zeros((1, 20, 10), bool)
    start[0, :3, :9] = True
    vertical_in_column_9 = 9
    for features in (dellacherie_features(start, [PIECE_I]).numpy(),
                     kernel_features(start, [PIECE_I])):  # fmt: skip
        f = features[0, vertical_in_column_9]
        assert f[ERODED] == 9
        assert f[LANDING] == 0 + (4 + 1) / 2
        assert list(f[ROW_T:]) == [2 * 20, 9 + 1, 0, 0]


reachable = st.tuples(
    st.integers(0, 20),
    st.floats(0.0, 1.0),
    st.integers(0, 6),
    st.integers(0, 2**32 - 1),
)


@settings(max_examples=150, deadline=None)
@given(reachable)
def test_the_kernel_computes_the_references_features_on_every_placement(case):
    """Random boards with no full row (a game never leaves one), every slot of a random piece."""
    height, density, piece, seed = case
    rng = np.random.default_rng(seed)
    start = np.zeros((1, 20, 10), bool)
    start[0, :height] = rng.random((height, 10)) < density
    start[0, np.arange(20), rng.integers(0, 10, 20)] = False
    np.testing.assert_array_equal(
        kernel_features(start, [piece]), dellacherie_features(start, [piece]).numpy()
    )


def test_kernel_features_name_a_bad_feature_set():
    with pytest.raises(ValueError, match="'dellacheri'"):
        kernel_features(np.zeros((1, 20, 10), bool), [0], "dellacheri")
