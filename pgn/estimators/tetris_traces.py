"""Algorithm 1's traces on Tetris (supplement 6.5-6.6), streamed inside a compiled game loop:
the estimator's half of the Tetris kernel. The simulator (pgn.envs.tetris.kernel) gives the
game's primitives (new_game, next_piece, choose, place); the loop here plays Gibbs games with them
from s* = the empty board and, at every step, accumulates Algorithm 1's traces for the gradient,
H2, H1' and Kakade's Fisher, the covariances deferred into Gram matrices (_play_traced): memory
O(d^2) per game whatever its length.
pgn.estimators.tetris_recurrent turns the per-game accumulators into Statistics.

Each game is seeded on its own (pgn.envs.tetris.game_seeds), so the outcome of game g depends on
its seeds and the weights only: not on the batch, the game's position or the thread count.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from pgn.envs.tetris.games import Games, checked_rules, numba_threads
from pgn.envs.tetris.kernel import TRACES, choose, new_game, next_piece, place


@njit(cache=True)
def gibbs_mean(phi, probs, n, mean):
    """mean (d,) = E_pi[phi] over the first n placements."""
    d = mean.shape[0]
    mean[:] = 0.0
    for k in range(n):
        if probs[k] > 0.0:
            for i in range(d):
                mean[i] += probs[k] * phi[k, i]


@njit(cache=True, fastmath=True)
def gibbs_covariance(phi, probs, n, mean, cov):
    """Adds Cov_pi[phi] (= -grad grad^T log pi, also the per-state Fisher) to cov (d, d)."""
    d = mean.shape[0]
    for k in range(n):
        p = probs[k]
        if p > 0.0:
            for i in range(d):
                pi = p * (phi[k, i] - mean[i])
                for j in range(d):
                    cov[i, j] += pi * (phi[k, j] - mean[j])


BUFFER = 250  # columns of a deferred Gram buffer: (d, 250) float64 stays in L1/L2, and rows
# 2,000 bytes apart do not share the L1's cache sets as rows 2,048 bytes apart do
TILE = 3  # the Gram matrices are built on TILE x TILE blocks (rows padded to a multiple)


@njit(cache=True, fastmath=True)
def _gram(left, right, fill, out):
    """out += X Y^T for the first `fill` columns X, Y (rows, fill) of two buffers, on the
    TILE x TILE blocks that meet the upper triangle (blocks below it are left alone). Each
    block's 9 dot products share 6 contiguous loads, so the loop is compute-bound."""
    rows = left.shape[0]
    for i in range(0, rows, TILE):
        for j in range(i, rows, TILE):
            a00 = a01 = a02 = a10 = a11 = a12 = a20 = a21 = a22 = 0.0
            for r in range(fill):
                x0, x1, x2 = left[i, r], left[i + 1, r], left[i + 2, r]
                y0, y1, y2 = right[j, r], right[j + 1, r], right[j + 2, r]
                a00 += x0 * y0
                a01 += x0 * y1
                a02 += x0 * y2
                a10 += x1 * y0
                a11 += x1 * y1
                a12 += x1 * y2
                a20 += x2 * y0
                a21 += x2 * y1
                a22 += x2 * y2
            out[i, j] += a00
            out[i, j + 1] += a01
            out[i, j + 2] += a02
            out[i + 1, j] += a10
            out[i + 1, j + 1] += a11
            out[i + 1, j + 2] += a12
            out[i + 2, j] += a20
            out[i + 2, j + 1] += a21
            out[i + 2, j + 2] += a22


@njit(cache=True, fastmath=True)
def _push_columns(phi, probs, n, chosen, buffer, fill, score):
    """Appends the columns sqrt(p_k) (phi_k - phi_chosen) of the other placements with p_k > 0
    to the buffer from column `fill` (room for n), and sets score = phi_chosen - E_pi phi =
    -sum_k p_k (phi_k - phi_chosen); returns the new fill."""
    d = score.shape[0]
    score[:] = 0.0
    for k in range(n):
        p = probs[k]
        if p > 0.0 and k != chosen:
            root = np.sqrt(p)
            for i in range(d):
                v = phi[k, i] - phi[chosen, i]
                buffer[i, fill] = root * v
                score[i] -= p * v
            fill += 1
    return fill


@njit(cache=True, fastmath=True)
def _add(target, scale, source):
    """target += scale * source, (rows, rows) both."""
    rows = target.shape[0]
    for i in range(rows):
        for j in range(rows):
            target[i, j] += scale * source[i, j]


@njit(cache=True)
def _symmetric(out, upper):
    """out (d, d) = the symmetric matrix whose upper triangle is upper's (upper (rows, rows))."""
    d = out.shape[0]
    for i in range(d):
        for j in range(i, d):
            out[i, j] = out[j, i] = upper[i, j]


@njit(cache=True)
def _close_scores(scores, weighted, fill, outer, weighted_outer, total, sum_h1, sum_fisher):
    """End of a trace segment (the next visit to s*, or the game's end) for the chosen scores'
    terms: with A' = sum_tau s s^T and B' = sum_tau C_tau s s^T over its steps (C_tau the
    segment's reward before tau, L = total all of it), H1' = sum_tau s s^T sum_{t >= tau} R_t
    gains L A' - B', since sum_{t >= tau} R_t = L - C_tau; the Fisher loses A' (_play_traced)."""
    _gram(scores, scores, fill, outer)
    _gram(scores, weighted, fill, weighted_outer)
    _add(sum_h1, total, outer)
    _add(sum_h1, -1.0, weighted_outer)
    _add(sum_fisher, -1.0, outer)
    outer[:, :] = 0.0
    weighted_outer[:, :] = 0.0


@njit(cache=True)
def _play_traced(seeds, weights, table, rules, grad, h2, fisher, h1):
    """One Gibbs game from the empty board with its traces (rules as the kernel's _play_one;
    mode TRACES); grad (d,), h2, fisher, h1 (d, d) receive the game's accumulators. Returns
    (lines, placements, afterstates evaluated, capped).

    Algorithm 1 with s* = the empty board: phi1 = sum_tau s_tau and Phi2 = -sum_tau Cov_tau over
    the steps since the last visit to s* (s_tau the chosen placement's score, Cov_tau = Cov_pi[phi]
    = -grad grad^T log pi at tau); each reward R_t adds R_t phi1 to Delta1 = grad and R_t Phi2 to
    Delta2 = h2; H1' = sum_tau s_tau s_tau^T (reward from tau on) (paper-notes 3.3); Kakade's
    Fisher = sum of Cov_t over every visited state.

    The covariance is shift-invariant, so with x_k = phi_k - phi_chosen, Cov_tau = G_tau -
    s_tau s_tau^T, where G_tau = sum_k p_k x_k x_k^T and s_tau = -sum_k p_k x_k: one pass over
    the placements gives the score and G's columns sqrt(p_k) x_k (the chosen one's is zero), and
    the s s^T terms are H1''s. G waits in a buffer until a reward needs the trace (or the buffer
    is full), then joins sum_tau G_tau as one Gram matrix: a Tetris game's reward falls every few
    placements, so each Gram spans dozens of columns and a reward costs one (rows, rows)
    addition. Delta2 = H1' - sum_t R_t sum_tau G_tau, the Fisher sum_tau G_tau - sum_tau s s^T.
    The chosen scores, one column per step, wait until their buffer is full or the segment ends
    (_close_scores)."""
    height, width, _, mode, max_placements, _, _ = rules
    d = weights.shape[0]
    rows = -(-d // TILE) * TILE
    game = new_game(seeds, height, width, table, d)
    phi, probs = game.phi, game.probs
    mean = np.zeros(d)
    score = np.zeros(d)  # s_tau
    phi1 = np.zeros(d)
    buffer = np.zeros((rows, BUFFER))  # rows d.. stay zero
    fill = 0
    gram = np.zeros((rows, rows))  # sum_tau G_tau in the segment, upper blocks
    scores = np.zeros((rows, BUFFER))
    weighted = np.zeros((rows, BUFFER))  # C_tau s_tau
    score_fill = 0
    outer = np.zeros((rows, rows))
    weighted_outer = np.zeros((rows, rows))
    sum_h2 = np.zeros((rows, rows))
    sum_fisher = np.zeros((rows, rows))
    sum_h1 = np.zeros((rows, rows))
    seg_total = 0.0  # L: the reward of the current segment so far
    cells = total_lines = placements = evaluated = 0
    capped = False
    while True:
        if max_placements > 0 and placements >= max_placements:
            capped = True
            break
        piece, n = next_piece(game, cells, weights, table, rules)
        evaluated += n
        chosen = choose(game, n, mode)
        if chosen < 0 or game.over[chosen]:  # no legal placement, or an overflowing one chosen
            break
        reward = game.lines[chosen]
        if cells == 0:  # s*, the empty board: the traces reset
            gibbs_mean(phi, probs, n, mean)
            _gram(buffer, buffer, fill, gram)
            _add(sum_fisher, 1.0, gram)
            gram[:, :] = 0.0
            _close_scores(
                scores, weighted, score_fill, outer, weighted_outer, seg_total, sum_h1, sum_fisher
            )
            fill = score_fill = 0
            seg_total = 0.0
            phi1[:] = 0.0
            gibbs_covariance(phi, probs, n, mean, sum_fisher)  # Kakade: every visited state
        else:
            if fill + n > BUFFER:
                _gram(buffer, buffer, fill, gram)
                fill = 0
            fill = _push_columns(phi, probs, n, chosen, buffer, fill, score)
            phi1 += score
            if score_fill == BUFFER:
                _gram(scores, scores, score_fill, outer)
                _gram(scores, weighted, score_fill, weighted_outer)
                score_fill = 0
            for i in range(d):
                scores[i, score_fill] = score[i]
                weighted[i, score_fill] = seg_total * score[i]
            score_fill += 1
        if reward > 0:
            for i in range(d):
                grad[i] += reward * phi1[i]
            _gram(buffer, buffer, fill, gram)
            fill = 0
            _add(sum_h2, -reward, gram)
        seg_total += reward
        place(game, table, piece, chosen, width)
        cells += 4 - width * reward
        total_lines += reward
        placements += 1
    _gram(buffer, buffer, fill, gram)  # the last segment's Fisher and H1'
    _add(sum_fisher, 1.0, gram)
    _close_scores(
        scores, weighted, score_fill, outer, weighted_outer, seg_total, sum_h1, sum_fisher
    )
    _add(sum_h2, 1.0, sum_h1)
    _symmetric(h2, sum_h2)
    _symmetric(fisher, sum_fisher)
    _symmetric(h1, sum_h1)
    return total_lines, placements, evaluated, capped


@njit(cache=True, parallel=True)
def play_traced_games(seeds, weights, height, width, feature_set, table, max_placements):
    """len(seeds) traced games (seeds (G, 2) uint64, weights (d,)): lines (G,), placements (G,),
    evaluated (G,), capped (G,), and the accumulators grad (G, d), h2, fisher, h1 (G, d, d)."""
    G, d = seeds.shape[0], weights.shape[0]
    out_lines = np.zeros(G, np.int64)
    out_placements = np.zeros(G, np.int64)
    out_evaluated = np.zeros(G, np.int64)
    out_capped = np.zeros(G, np.bool_)
    grad = np.zeros((G, d))
    h2 = np.zeros((G, d, d))
    fisher = np.zeros((G, d, d))
    h1 = np.zeros((G, d, d))
    rules = (height, width, feature_set, TRACES, max_placements, 0.0, 0)
    for g in prange(G):
        lines, placements, evaluated, capped = _play_traced(
            seeds[g], weights, table, rules, grad[g], h2[g], fisher[g], h1[g]
        )
        out_lines[g] = lines
        out_placements[g] = placements
        out_evaluated[g] = evaluated
        out_capped[g] = capped
    return out_lines, out_placements, out_evaluated, out_capped, grad, h2, fisher, h1


def play_traced(
    weights,
    seeds: np.ndarray,
    *,
    feature_set: str = "bertsekas",
    width: int = 10,
    height: int = 20,
    max_placements: int = 0,
    threads: int = 1,
) -> Games:
    """One Gibbs game with Algorithm 1's traces per row of `seeds` (pgn.envs.tetris.game_seeds),
    checked as pgn.envs.tetris.play checks its arguments: Games with grad, h2, fisher, h1."""
    weights, seeds, feature_code, table = checked_rules(weights, seeds, feature_set, width, height)
    with numba_threads(threads):
        result = play_traced_games(
            seeds, weights, height, width, feature_code, table, max_placements
        )
    lines, placements, evaluated, capped, grad, h2, fisher, h1 = result
    slots = np.full((len(lines), 0), -1, np.int64)
    return Games(lines, placements, evaluated, capped, grad, h2, fisher, h1, slots)
