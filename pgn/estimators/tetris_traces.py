"""Algorithm 1's traces on Tetris (supplement 6.5-6.6), streamed inside a compiled game loop:
the estimator's half of the Tetris kernel. The simulator (pgn.envs.tetris.kernel) gives the
game's primitives (new_game, next_piece, choose, place); the loop here plays Gibbs games with them
from s* = the empty board and, at every step, accumulates the score traces, H2's and Kakade's
Fisher's deferred Gram matrices and H1', memory O(d^2) per game whatever its length.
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
def gibbs_score(phi, probs, n, chosen, mean, score):
    """Closed form of the Gibbs score at one state: mean = E_pi[phi] (d,), and
    score = phi_chosen - mean = grad_w log pi(chosen) (d,)."""
    d = mean.shape[0]
    mean[:] = 0.0
    for k in range(n):
        if probs[k] > 0.0:
            for i in range(d):
                mean[i] += probs[k] * phi[k, i]
    for i in range(d):
        score[i] = phi[chosen, i] - mean[i]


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


BUFFER = 256  # columns of the deferred Gram buffer: (d, 256) float64 stays in L1/L2


@njit(cache=True, fastmath=True)
def _flush(buffer, weights, fill, plain, weighted):
    """plain += X X^T and weighted += X diag(c) X^T over the buffer's first `fill` columns, on
    the upper triangle (entries below it get partial sums that _mirror overwrites). Four rows of
    X share each load of a fifth, so the contiguous dot products are compute-bound."""
    d = buffer.shape[0]
    for i0 in range(0, d, 4):
        i1, i2, i3 = min(i0 + 1, d - 1), min(i0 + 2, d - 1), min(i0 + 3, d - 1)
        for j in range(i0, d):
            a0 = a1 = a2 = a3 = 0.0
            b0 = b1 = b2 = b3 = 0.0
            for r in range(fill):
                x = buffer[j, r]
                y = weights[r] * x
                a0 += buffer[i0, r] * x
                a1 += buffer[i1, r] * x
                a2 += buffer[i2, r] * x
                a3 += buffer[i3, r] * x
                b0 += buffer[i0, r] * y
                b1 += buffer[i1, r] * y
                b2 += buffer[i2, r] * y
                b3 += buffer[i3, r] * y
            plain[i0, j] += a0
            weighted[i0, j] += b0
            if i0 + 1 < d:
                plain[i1, j] += a1
                weighted[i1, j] += b1
            if i0 + 2 < d:
                plain[i2, j] += a2
                weighted[i2, j] += b2
            if i0 + 3 < d:
                plain[i3, j] += a3
                weighted[i3, j] += b3


@njit(cache=True)
def _close_segment(buffer, weights, fill, seg_a, seg_b, total, h2, fisher):
    """End of a trace segment (the next visit to s*, or game over). With A = sum_tau Cov_tau and
    B = sum_tau C_tau Cov_tau over its steps (C_tau: reward before tau in the segment, L: the
    segment's reward), Algorithm 1's Delta2 = sum_t R_t Phi2_t gains -(L A - B), because
    sum_{t >= tau} R_t = L - C_tau; the Fisher gains A."""
    _flush(buffer, weights, fill, seg_a, seg_b)
    d = seg_a.shape[0]
    for i in range(d):
        for j in range(i, d):
            h2[i, j] -= total * seg_a[i, j] - seg_b[i, j]
            fisher[i, j] += seg_a[i, j]
    seg_a[:, :] = 0.0
    seg_b[:, :] = 0.0


@njit(cache=True)
def _close_scores(buffer, weights, fill, seg_a, seg_b, total, h1):
    """The same for H1' = sum_tau s_tau s_tau^T sum_{t >= tau} R_t (paper-notes 3.3), s_tau the
    chosen placement's score: with A' = sum_tau s s^T and B' = sum_tau C_tau s s^T it gains
    L A' - B'."""
    _flush(buffer, weights, fill, seg_a, seg_b)
    d = seg_a.shape[0]
    for i in range(d):
        for j in range(i, d):
            h1[i, j] += total * seg_a[i, j] - seg_b[i, j]
    seg_a[:, :] = 0.0
    seg_b[:, :] = 0.0


@njit(cache=True)
def _end_traces(grams, scores, fill, score_fill, total, h2, fisher, h1):
    """Game over or capped: close the last segment and fill in the lower triangles."""
    _close_segment(grams[0], grams[1], fill, grams[2], grams[3], total, h2, fisher)
    _close_scores(scores[0], scores[1], score_fill, scores[2], scores[3], total, h1)
    _mirror(h2)
    _mirror(fisher)
    _mirror(h1)


@njit(cache=True)
def _mirror(matrix):
    for i in range(matrix.shape[0]):
        for j in range(i):
            matrix[i, j] = matrix[j, i]


@njit(cache=True)
def _play_traced(seeds, weights, table, rules, grad, h2, fisher, h1):
    """One Gibbs game from the empty board with its traces (rules as the kernel's _play_one;
    mode TRACES); grad (d,), h2, fisher, h1 (d, d) receive the game's accumulators. Returns
    (lines, placements, afterstates evaluated, capped)."""
    height, width, _, mode, max_placements, _, _ = rules
    d = weights.shape[0]
    game = new_game(seeds, height, width, table, d)
    phi, probs = game.phi, game.probs
    mean = np.zeros(d)
    score = np.zeros(d)
    phi1 = np.zeros(d)
    # Cov_t = sum_k p_k (phi_k - mean)(phi_k - mean)^T is deferred: columns sqrt(p_k)(phi_k -
    # mean) wait in a buffer, weighted by C_t, and become the Gram matrices A and B in batches.
    buffer = np.zeros((d, BUFFER))
    buffer_weights = np.zeros(BUFFER)
    fill = 0
    seg_a = np.zeros((d, d))
    seg_b = np.zeros((d, d))
    # H1' defers the chosen score's outer product the same way, one column per step
    score_buffer = np.zeros((d, BUFFER))
    score_weights = np.zeros(BUFFER)
    score_fill = 0
    score_a = np.zeros((d, d))
    score_b = np.zeros((d, d))
    grams = (buffer, buffer_weights, seg_a, seg_b)
    score_grams = (score_buffer, score_weights, score_a, score_b)
    seg_total = 0.0  # L: reward of the current segment
    seg_before = 0.0  # C: reward of the segment before this step
    cells = total_lines = placements = evaluated = 0
    while True:
        if max_placements > 0 and placements >= max_placements:
            _end_traces(grams, score_grams, fill, score_fill, seg_total, h2, fisher, h1)
            return total_lines, placements, evaluated, True
        piece, n = next_piece(game, cells, weights, table, rules)
        evaluated += n
        chosen = choose(game, n, mode)
        if chosen < 0 or game.over[chosen]:  # no legal placement, or an overflowing one chosen
            _end_traces(grams, score_grams, fill, score_fill, seg_total, h2, fisher, h1)
            return total_lines, placements, evaluated, False
        reward = game.lines[chosen]
        gibbs_score(phi, probs, n, chosen, mean, score)
        if cells == 0:  # s*, the empty board: a new segment, the traces reset
            _close_segment(buffer, buffer_weights, fill, seg_a, seg_b, seg_total, h2, fisher)
            _close_scores(score_buffer, score_weights, score_fill, score_a, score_b, seg_total, h1)
            fill = 0
            score_fill = 0
            seg_total = 0.0
            seg_before = 0.0
            phi1[:] = 0.0
            gibbs_covariance(phi, probs, n, mean, fisher)  # Kakade: every visited state
        else:
            phi1 += score
            if score_fill == BUFFER:
                _flush(score_buffer, score_weights, score_fill, score_a, score_b)
                score_fill = 0
            score_buffer[:, score_fill] = score
            score_weights[score_fill] = seg_before
            score_fill += 1
            for k in range(n):
                if probs[k] > 0.0:
                    if fill == BUFFER:
                        _flush(buffer, buffer_weights, fill, seg_a, seg_b)
                        fill = 0
                    root = np.sqrt(probs[k])
                    for i in range(d):
                        buffer[i, fill] = root * (phi[k, i] - mean[i])
                    buffer_weights[fill] = seg_before
                    fill += 1
        if reward > 0:
            for i in range(d):
                grad[i] += reward * phi1[i]
        seg_total += reward
        seg_before += reward
        place(game, table, piece, chosen, width)
        cells += 4 - width * reward
        total_lines += reward
        placements += 1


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
