"""The compiled Tetris simulator: one game per loop iteration on bitboard rows, parallel over
games (numba `prange`), with incremental afterstate features (tetris-performance.md, section 4).

Every game g plays from its own pair of 64-bit seeds (pieces, action noise), drawn from splitmix64
streams, so its outcome depends on nothing but its seeds and the weights: not on the number of
games, the game's position, or the thread count. Compiled functions are cached on disk
(`cache=True`), so only the first run on a machine pays for compilation.

Modes: GREEDY (MDPTetris's evaluation rule: the first placement whose score beats the best so far
by more than 1e-30 wins, the best starting at -1e100 with slot 0), GIBBS (softmax sampling). The
game's primitives (new_game, next_piece, choose, place) are what a loop over a game is made of:
play_games's, and the estimator's that plays Gibbs games while accumulating supplement Algorithm
1's traces (pgn.estimators.tetris_traces, mode TRACES: choose treats it as GIBBS).
A placement's score is reward_weight x (lines it clears) + weights . features of its afterstate.

Feature sets: BERTSEKAS (W heights, W - 1 differences, wall height, holes), DELLACHERIE (the six),
ALL (every feature of an MDPTetris policy file: constant, Dellacherie's six, wall height, W
heights, W - 1 differences; 2W + 7 in all).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

GREEDY, GIBBS, TRACES = 0, 1, 2
BERTSEKAS, DELLACHERIE, ALL = 0, 1, 2
# What an overflowing placement (the piece sticks out above the top; it clears no lines and ends
# the game) is worth: illegal (never played while another is legal), 0, or its features' score.
ILLEGAL, ZERO, RATED = 0, 1, 2
CUTOFF = 40.0  # exp(-40) ~ 4e-18: scores this far below the best get probability 0

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


@njit(cache=True)
def splitmix64(state):
    """Advance state (1,) uint64 and return the next 64-bit output (Steele et al. 2014)."""
    state[0] += _GOLDEN
    z = state[0]
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@njit(cache=True)
def _piece(state):
    return np.int64(((splitmix64(state) >> np.uint64(32)) * np.uint64(7)) >> np.uint64(32))


@njit(cache=True)
def _uniform(state):
    return np.float64(splitmix64(state) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def _recompute_heights(rows, top, width, heights):
    for c in range(width):
        heights[c] = 0
        bit = np.int64(1) << c
        for r in range(top - 1, -1, -1):
            if rows[r] & bit:
                heights[c] = r + 1
                break


@njit(cache=True)
def _clear(rows, top, full):
    """Remove full rows below `top`, shifting the rest down; returns the number removed."""
    write = 0
    for r in range(top):
        if rows[r] != full:
            rows[write] = rows[r]
            write += 1
    for r in range(write, top):
        rows[r] = 0
    return top - write


@njit(cache=True)
def _popcount(x):
    n = 0
    while x:
        x &= x - 1
        n += 1
    return n


@njit(cache=True)
def _dellacherie(rows, height, width, landing, eroded, out):
    """Dellacherie's six features of the afterstate rows[:height] (pgn.envs.tetris docstring;
    pgn.envs.tetris.board._dellacherie is the plain definition) into out (6,)."""
    full = (np.int64(1) << width) - 1
    pairs = (np.int64(1) << (width + 1)) - 1  # the width + 1 neighbouring pairs of a walled row
    row_t = 0
    col_t = 0
    holes = 0
    covered = np.int64(0)
    below = full  # the floor counts as filled
    for r in range(height):
        walled = (np.int64(1) << (width + 1)) | (rows[r] << 1) | 1
        row_t += _popcount((walled ^ (walled >> 1)) & pairs)
        col_t += _popcount(rows[r] ^ below)
        below = rows[r]
    col_t += _popcount(below)  # the space above the board counts as empty
    for r in range(height - 1, -1, -1):
        holes += _popcount(covered & ~rows[r])
        covered |= rows[r]
    wells = 0
    for c in range(width):
        empty_below = 0  # consecutive empty cells directly below row r in column c
        for r in range(height):
            if (rows[r] >> c) & 1:
                empty_below = 0
                continue
            walled = (np.int64(1) << (width + 1)) | (rows[r] << 1) | 1  # bit c + 1 = column c
            if (walled >> c) & 1 and (walled >> (c + 2)) & 1:
                wells += 1 + empty_below
            empty_below += 1
    out[0] = landing
    out[1] = eroded
    out[2] = row_t
    out[3] = col_t
    out[4] = holes
    out[5] = wells


@njit(cache=True)
def evaluate_afterstates(
    rows,
    heights,
    cells,
    piece,
    height,
    width,
    feature_set,
    table,
    weights,
    reward_weight,
    overflow,
    scratch,
    hbuf,
    phi,
    scores,
    legal,
    over,
    lines,
    landing,
):
    """Features, score, line count, legality and overflow of every slot of `piece`; returns the
    slot count. An overflowing slot is illegal, or legal with over[k] set (overflow ZERO, RATED)."""
    start, count, column, pwidth, pheight, masks, bottom, top = table
    full = (np.int64(1) << width) - 1
    stack = 0
    for c in range(width):
        stack = max(stack, heights[c])
    n = count[piece]
    d = weights.shape[0]
    # ALL computes Dellacherie's loops only when a weight needs them (holes come from the heights)
    board_scan = feature_set == DELLACHERIE
    if feature_set == ALL:
        for i in (1, 2, 3, 4, 6):
            board_scan = board_scan or weights[i] != 0.0
    for k in range(n):
        slot = start[piece] + k
        c0 = column[slot]
        ph = pheight[slot]
        y = 0
        for j in range(pwidth[slot]):
            y = max(y, heights[c0 + j] - bottom[slot, j])
        over[k] = y + ph > height
        legal[k] = overflow != ILLEGAL or not over[k]
        if not legal[k]:
            continue
        landing[k] = y
        cleared = 0
        if not over[k]:
            for r in range(ph):
                if (rows[y + r] | masks[slot, r]) == full:
                    cleared += 1
        lines[k] = cleared
        if over[k] and overflow == ZERO:
            scores[k] = 0.0
            continue
        if not board_scan and cleared == 0:
            for c in range(width):
                hbuf[c] = heights[c]
            for j in range(pwidth[slot]):
                hbuf[c0 + j] = y + top[slot, j]
            after_cells = cells + 4
        else:
            limit = max(stack, y + ph)
            for r in range(limit):
                scratch[r] = rows[r]
            piece_cells = 0
            for r in range(ph):
                scratch[y + r] |= masks[slot, r]
                if scratch[y + r] == full:
                    x = masks[slot, r]
                    while x:
                        x &= x - 1
                        piece_cells += 1
            if cleared > 0:
                _clear(scratch, limit, full)
            after_cells = cells + 4 - width * cleared
            if board_scan:
                board = max(height, limit)  # an overflowing board keeps its cells above the top
                for r in range(limit, board):
                    scratch[r] = 0
                first = 1 if feature_set == ALL else 0
                _dellacherie(
                    scratch,
                    board,
                    width,
                    y + (ph + 1) / 2,
                    cleared * piece_cells,
                    phi[k, first : first + 6],
                )
            if feature_set != DELLACHERIE:
                _recompute_heights(scratch, limit, width, hbuf)
        if feature_set == BERTSEKAS:
            total = 0
            tallest = 0
            for c in range(width):
                phi[k, c] = hbuf[c]
                total += hbuf[c]
                tallest = max(tallest, hbuf[c])
            for c in range(width - 1):
                phi[k, width + c] = abs(hbuf[c] - hbuf[c + 1])
            phi[k, 2 * width - 1] = tallest
            phi[k, 2 * width] = total - after_cells
        elif feature_set == ALL:
            total = 0
            tallest = 0
            for c in range(width):
                phi[k, 8 + c] = hbuf[c]
                total += hbuf[c]
                tallest = max(tallest, hbuf[c])
            for c in range(width - 1):
                phi[k, 8 + width + c] = abs(hbuf[c] - hbuf[c + 1])
            phi[k, 0] = 1.0
            phi[k, 5] = total - after_cells  # holes, as _dellacherie counts them
            phi[k, 7] = tallest
        s = reward_weight * cleared
        for i in range(d):
            s += weights[i] * phi[k, i]
        scores[k] = s
    return n


@njit(cache=True)
def gibbs_probabilities(scores, legal, n, probs):
    """Softmax over the legal slots (0 elsewhere, and below the exp cut-off)."""
    best = -np.inf
    for k in range(n):
        if legal[k] and scores[k] > best:
            best = scores[k]
    total = 0.0
    for k in range(n):
        if legal[k] and scores[k] - best > -CUTOFF:
            probs[k] = np.exp(scores[k] - best)
            total += probs[k]
        else:
            probs[k] = 0.0
    for k in range(n):
        probs[k] /= total


class Game(NamedTuple):
    """One game's state and workspace: the two random streams (1,) uint64, the board's rows
    (height + 4,) int64 with its column heights (width,), scratch rows and heights, and per slot
    of the current piece (A, the most slots of any piece): features phi (A, d), scores,
    probabilities, legal, overflowing, lines cleared and landing row."""

    pieces_state: np.ndarray
    noise_state: np.ndarray
    rows: np.ndarray
    scratch: np.ndarray
    heights: np.ndarray
    hbuf: np.ndarray
    phi: np.ndarray
    scores: np.ndarray
    probs: np.ndarray
    legal: np.ndarray
    over: np.ndarray
    lines: np.ndarray
    landing: np.ndarray


@njit(cache=True)
def new_game(seeds, height, width, table, d):
    """The empty board of a game seeded by seeds (2,) uint64 (pieces, action noise)."""
    A = 0
    for p in range(7):
        A = max(A, table[1][p])
    pieces_state = np.empty(1, np.uint64)
    pieces_state[0] = seeds[0]
    noise_state = np.empty(1, np.uint64)
    noise_state[0] = seeds[1]
    return Game(
        pieces_state,
        noise_state,
        np.zeros(height + 4, np.int64),
        np.zeros(height + 4, np.int64),
        np.zeros(width, np.int64),
        np.zeros(width, np.int64),
        np.zeros((A, d)),
        np.zeros(A),
        np.zeros(A),
        np.zeros(A, np.bool_),
        np.zeros(A, np.bool_),
        np.zeros(A, np.int64),
        np.zeros(A, np.int64),
    )


@njit(cache=True)
def next_piece(game, cells, weights, table, rules):
    """Draw the next piece and evaluate its slots (evaluate_afterstates): (piece, slot count)."""
    height, width, feature_set, _, _, reward_weight, overflow = rules
    piece = _piece(game.pieces_state)
    n = evaluate_afterstates(
        game.rows,
        game.heights,
        cells,
        piece,
        height,
        width,
        feature_set,
        table,
        weights,
        reward_weight,
        overflow,
        game.scratch,
        game.hbuf,
        game.phi,
        game.scores,
        game.legal,
        game.over,
        game.lines,
        game.landing,
    )
    return piece, n


@njit(cache=True)
def choose(game, n, mode):
    """The slot played among the first n, or -1 if none is legal. GREEDY: MDPTetris's rule
    (module docstring). GIBBS (and TRACES): a draw from the softmax, which it leaves in
    game.probs."""
    scores, legal, probs = game.scores, game.legal, game.probs
    if mode == GREEDY:
        best = -1e100
        chosen = 0
        for k in range(n):
            if legal[k] and scores[k] - best > 1e-30:
                best = scores[k]
                chosen = k
        return chosen if legal[chosen] else -1
    chosen = -1
    for k in range(n):
        if legal[k]:
            chosen = k
    if chosen >= 0:
        gibbs_probabilities(scores, legal, n, probs)
        for k in range(n):
            if probs[k] > 0.0:
                chosen = k  # the last slot with mass, should rounding leave u >= sum
        u = _uniform(game.noise_state)
        acc = 0.0
        for k in range(n):
            if probs[k] > 0.0:
                acc += probs[k]
                if u < acc:
                    chosen = k
                    break
    return chosen


@njit(cache=True)
def place(game, table, piece, chosen, width):
    """Drop the piece in slot `chosen` and clear full rows; returns the lines cleared."""
    reward = game.lines[chosen]
    rows, heights = game.rows, game.heights
    slot = table[0][piece] + chosen
    y = game.landing[chosen]
    for r in range(table[4][slot]):
        rows[y + r] |= table[5][slot, r]
    if reward > 0:
        stack = 0
        for c in range(width):
            stack = max(stack, heights[c])
        top_row = max(stack, y + table[4][slot])
        _clear(rows, top_row, (np.int64(1) << width) - 1)
        _recompute_heights(rows, top_row, width, heights)
    else:
        for j in range(table[3][slot]):
            heights[table[2][slot] + j] = y + table[7][slot, j]
    return reward


@njit(cache=True)
def _play_one(seeds, weights, table, rules, log):
    """One game from the empty board, greedy or Gibbs, under rules = (height, width,
    feature_set, mode, max_placements, reward_weight, overflow) as play_games takes them.
    Returns (lines, placements, afterstates evaluated, capped); the table slot of each of the
    first len(log) placements goes into log."""
    height, width, _, mode, max_placements, _, _ = rules
    game = new_game(seeds, height, width, table, weights.shape[0])
    cells = total_lines = placements = evaluated = 0
    while True:
        if max_placements > 0 and placements >= max_placements:
            return total_lines, placements, evaluated, True
        piece, n = next_piece(game, cells, weights, table, rules)
        evaluated += n
        chosen = choose(game, n, mode)
        if chosen < 0 or game.over[chosen]:  # no legal placement, or an overflowing one chosen
            return total_lines, placements, evaluated, False
        if placements < log.shape[0]:
            log[placements] = table[0][piece] + chosen
        reward = place(game, table, piece, chosen, width)
        cells += 4 - width * reward
        total_lines += reward
        placements += 1


@njit(cache=True, parallel=True)
def play_games(
    seeds,
    weights,
    height,
    width,
    feature_set,
    table,
    mode,
    max_placements,
    reward_weight,
    overflow,
    record,
):
    """Play len(seeds) games, GREEDY or GIBBS (the traced games of Algorithm 1 are the
    estimator's: pgn.estimators.tetris_traces). seeds (G, 2) uint64; weights (d,);
    reward_weight and overflow as in the module's docstring (0 and ILLEGAL for the Gibbs
    policy); record: how many placements of each game to log (slots (G, record) int64, -1 past
    the game's end). Returns lines (G,), placements (G,), evaluated (G,), capped (G,), slots."""
    G = seeds.shape[0]
    out_lines = np.zeros(G, np.int64)
    out_placements = np.zeros(G, np.int64)
    out_evaluated = np.zeros(G, np.int64)
    out_capped = np.zeros(G, np.bool_)
    slots = np.full((G, record), -1, np.int64)
    rules = (height, width, feature_set, mode, max_placements, reward_weight, overflow)
    for g in prange(G):
        lines, placements, evaluated, capped = _play_one(seeds[g], weights, table, rules, slots[g])
        out_lines[g] = lines
        out_placements[g] = placements
        out_evaluated[g] = evaluated
        out_capped[g] = capped
    return out_lines, out_placements, out_evaluated, out_capped, slots
