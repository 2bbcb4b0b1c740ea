"""Tetris: hand-built boards, properties of afterstates, the kernel against the plain reference
game, invariance to batch and threads, and Algorithm 1's traces against torch.func."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from pgn.envs.tetris import (
    afterstates,
    bertsekas_features,
    dellacherie_features,
    game_seeds,
    grid_to_rows,
    play,
    rows_to_grid,
)
from pgn.estimators.tetris_traces import play_traced
from pgn.policies import GibbsPolicy
from tests.tetris_reference import play_reference, sum_in_order

WEAK = np.zeros(21)
WEAK[19], WEAK[20] = -1.0, -1.0  # max height and holes: games of a few dozen placements
MEDIOCRE = np.array([0.0] * 10 + [-1.0] * 9 + [-1.0, -4.0])  # ~300 placements per game
NARROW = np.array([0.0] * 4 + [-1.0] * 3 + [-1.0, -4.0])  # the same on a 4-wide board
PIECE_I, PIECE_O = 0, 1


def board(*rows_from_bottom: str) -> torch.Tensor:
    """A (1, 20, 10) grid from strings like '##..#.....' (bottom row first)."""
    grid = torch.zeros(1, 20, 10, dtype=torch.bool)
    for r, text in enumerate(rows_from_bottom):
        grid[0, r] = torch.tensor([c == "#" for c in text])
    return grid


def test_hand_built_board_features():
    grid = board("##.#######", "#..#......", "##.#...#..", ".......#..")
    f = bertsekas_features(grid)[0].tolist()
    assert f[:10] == [3, 3, 0, 3, 1, 1, 1, 4, 1, 1]
    assert f[10:19] == [0, 3, 3, 2, 0, 0, 3, 3, 0]
    assert f[19] == 4
    assert f[20] == 2  # row 1 of column 1 under an overhang, and of column 7 under its stack
    d = dellacherie_features(grid, torch.tensor([PIECE_O]))[0, 0].tolist()
    assert d[0] == 3 + 1.5  # the O on columns 0-1 lands on row 3: rows 4-5 1-based, mid 4.5
    assert d[1] == 0 and d[4] == 2


def test_full_width_clear_and_round_trip():
    grid = board("#########.", "#########.", "#########.", "#########.")
    after, lines, legal = afterstates(grid, torch.tensor([PIECE_I]))
    vertical_last = 9  # MDPTetris's order: the vertical I first, columns 0..9
    assert lines[0, vertical_last] == 4 and legal[0, vertical_last]
    assert not after[0, vertical_last].any()
    assert bertsekas_features(after[0, vertical_last : vertical_last + 1])[0].sum() == 0
    d = dellacherie_features(grid, torch.tensor([PIECE_I]))[0, vertical_last]
    assert d[1] == 16  # 4 lines x 4 piece cells eroded
    torch.testing.assert_close(rows_to_grid(grid_to_rows(grid), 10), grid)


def test_illegal_when_sticking_out_above_the_top():
    grid = torch.zeros(1, 20, 10, dtype=torch.bool)
    grid[0, :19, 0] = True  # column 0 is 19 high
    _, _, legal = afterstates(grid, torch.tensor([PIECE_I]))
    assert not legal[0, 0]  # vertical I on column 0 would reach row 22
    assert legal[0, 10]  # a horizontal I over columns 0-3 lands on row 19, the top row
    assert legal[0, 11]  # and over columns 1-4 on the floor


grids = st.lists(st.integers(0, (1 << 10) - 1), min_size=20, max_size=20).map(
    lambda rows: rows_to_grid(np.array([rows]), 10)
)


@settings(max_examples=60, deadline=None)
@given(grid=grids, piece=st.integers(0, 6))
def test_afterstate_properties(grid, piece):
    """cells after = cells before + 4 - width x lines; heights stay on the board; every legal
    placement is inside it."""
    after, lines, legal = afterstates(grid, torch.tensor([piece]))
    before = int(grid.sum())
    for k in torch.nonzero(legal[0]).flatten().tolist():
        assert int(after[0, k].sum()) == before + 4 - 10 * int(lines[0, k])
        assert bertsekas_features(after[0, k : k + 1])[0, :10].max() <= 20
    assert int(legal[0].sum()) <= 34


def matches_reference(mode: str, n_games: int, seed: int):
    seeds = game_seeds(seed, n_games)
    kernel = play(WEAK, seeds, mode=mode)
    for g in range(n_games):
        lines, placements = play_reference(WEAK, [int(s) for s in seeds[g]], mode)
        assert (kernel.lines[g], kernel.placements[g]) == (lines, placements), f"game {g}"
    assert kernel.lines.sum() > 0


@pytest.mark.parametrize("mode, n_games", [("greedy", 12), ("gibbs", 40)])
def test_kernel_matches_the_plain_reference_game_for_game(mode, n_games):
    matches_reference(mode, n_games, seed=7)


def test_kernel_dellacherie_features_match_the_reference():
    """Dellacherie's hand weights (landing -1, eroded +1, row and column transitions -1, holes -4,
    wells -1), greedy: the kernel's board-rebuilding feature path against the numpy one."""
    weights = np.array([-1.0, 1.0, -1.0, -1.0, -4.0, -1.0])
    seeds = game_seeds(9, 3)
    kernel = play(weights, seeds, mode="greedy", feature_set="dellacherie", max_placements=150)
    for g in range(3):
        lines, placements = reference_capped(weights, seeds[g], 150)
        assert (kernel.lines[g], kernel.placements[g]) == (lines, placements), f"game {g}"
    assert kernel.lines.sum() > 20


def reference_capped(weights, seeds, cap):
    """The reference game cut after `cap` placements (the kernel's max_placements)."""

    class Capped(list):
        def append(self, item):
            super().append(item)
            if len(self) == cap:
                raise StopIteration

    steps = Capped()
    try:
        play_reference(
            weights, [int(s) for s in seeds], "greedy", record=steps, features="dellacherie"
        )
    except StopIteration:
        pass
    return sum(step[3] for step in steps), len(steps)


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["greedy", "gibbs"])
def test_kernel_matches_the_reference_on_200_games(mode):
    matches_reference(mode, 200, seed=8)


def test_outcomes_do_not_depend_on_batch_size_position_or_threads():
    seeds = game_seeds(11, 200)
    full = play_traced(WEAK, seeds, threads=1)
    part = play_traced(WEAK, seeds[50:80], threads=2)
    assert np.array_equal(full.lines[50:80], part.lines)
    assert np.array_equal(full.placements[50:80], part.placements)
    assert np.array_equal(full.h2[50:80], part.h2) and np.array_equal(full.grad[50:80], part.grad)
    assert np.array_equal(full.fisher[50:80], part.fisher)


def test_traces_equal_algorithm_1_with_torch_func_derivatives():
    """Kernel's per-game Delta1, Delta2, H1' and Fisher (deferred Gram matrices) against Algorithm 1
    written out with GibbsPolicy's torch.func score and Hessian on the recorded states."""
    seeds = game_seeds(13, 6)
    kernel = play_traced(WEAK, seeds)
    policy = GibbsPolicy(21)
    w = torch.tensor(WEAK)
    for g in range(6):
        record = []
        play_reference(WEAK, [int(s) for s in seeds[g]], "gibbs", record=record)
        phi1, phi2 = torch.zeros(21, dtype=torch.float64), torch.zeros(21, 21, dtype=torch.float64)
        delta1, delta2 = torch.zeros_like(phi1), torch.zeros_like(phi2)
        fisher, psi, h1 = torch.zeros_like(phi2), torch.zeros_like(phi2), torch.zeros_like(phi2)
        for phi, legal, chosen, reward, empty in record:
            obs = (torch.tensor(phi), torch.tensor(legal))
            action = torch.tensor(chosen)
            score = torch.func.grad(policy.log_prob)(w, obs, action)
            hess = torch.func.hessian(policy.log_prob)(w, obs, action)
            phi1 = torch.zeros_like(phi1) if empty else phi1 + score
            phi2 = torch.zeros_like(phi2) if empty else phi2 + hess
            psi = torch.zeros_like(psi) if empty else psi + torch.outer(score, score)
            h1 += reward * psi
            delta1 += reward * phi1
            delta2 += reward * phi2
            fisher -= hess
        assert len(record) == kernel.placements[g]
        torch.testing.assert_close(torch.tensor(kernel.grad[g]), delta1, rtol=1e-9, atol=1e-9)
        torch.testing.assert_close(torch.tensor(kernel.h2[g]), delta2, rtol=1e-9, atol=1e-8)
        torch.testing.assert_close(torch.tensor(kernel.fisher[g]), fisher, rtol=1e-9, atol=1e-8)
        torch.testing.assert_close(torch.tensor(kernel.h1[g]), h1, rtol=1e-9, atol=1e-8)


def _algorithm_1_closed_form(record, weights):
    """Algorithm 1 on a recorded game with the Gibbs policy's closed forms (score phi_chosen -
    E_pi phi, Hessian -Cov_pi phi; the torch.func test above checks these forms): grad, h2,
    fisher, h1 (d,), (d, d) x 3."""
    d = len(weights)
    phi1, phi2, psi = np.zeros(d), np.zeros((d, d)), np.zeros((d, d))
    grad, h2, fisher, h1 = np.zeros(d), np.zeros((d, d)), np.zeros((d, d)), np.zeros((d, d))
    for phi, legal, chosen, reward, empty in record:
        scores = np.array([sum_in_order(weights, row) for row in phi])
        best = scores[legal].max()
        probs = np.where(legal & (scores - best > -40), np.exp(scores - best), 0.0)
        probs /= probs.sum()
        mean = probs @ phi
        score = phi[chosen] - mean
        cov = (phi - mean).T @ (probs[:, None] * (phi - mean))
        phi1 = np.zeros(d) if empty else phi1 + score
        phi2 = np.zeros((d, d)) if empty else phi2 - cov
        psi = np.zeros((d, d)) if empty else psi + np.outer(score, score)
        grad += reward * phi1
        h2 += reward * phi2
        h1 += reward * psi
        fisher += cov
    return grad, h2, fisher, h1


@pytest.mark.parametrize(
    "width, weights, seed, games",
    [
        (10, MEDIOCRE, 3, 2),  # 497 and 334 placements: every buffer fills and flushes
        (4, NARROW, 5, 12),  # a 4-wide board empties again: the traces reset mid-game
    ],
)
def test_long_games_and_resets_equal_algorithm_1(width, weights, seed, games):
    """The deferred traces on games that overflow both Gram buffers (more than 250 columns
    between rewards, more than 250 steps in a segment) and that revisit s* mid-game, against
    Algorithm 1 written out step by step on the reference simulator's recorded games."""
    seeds = game_seeds(seed, games)
    kernel = play_traced(weights, seeds, width=width)
    resets = 0
    for g in range(games):
        record = []
        play_reference(weights, [int(s) for s in seeds[g]], "gibbs", width=width, record=record)
        resets += sum(step[4] for step in record) - 1
        assert len(record) == kernel.placements[g]
        expected = _algorithm_1_closed_form(record, weights)
        for name, value in zip(("grad", "h2", "fisher", "h1"), expected, strict=True):
            scale = max(np.abs(value).max(), 1.0)
            assert np.abs(getattr(kernel, name)[g] - value).max() <= 1e-10 * scale, name
    assert resets > 0 if width == 4 else kernel.placements.max() > 250


def test_estimates_are_definite():
    games = play_traced(WEAK, game_seeds(17, 300))
    h2, fisher = games.h2.mean(0), games.fisher.mean(0)
    assert np.linalg.eigvalsh(h2).max() <= 1e-9 * np.abs(h2).max()
    assert np.linalg.eigvalsh(fisher).min() >= -1e-9 * np.abs(fisher).max()
    assert (np.diagonal(h2) <= 0).all()


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match=r"bertsekas features on width 10 need 21 weights"):
        play(np.zeros(5), game_seeds(0, 2))
    with pytest.raises(ValueError, match="mode must be one of"):
        play(WEAK, game_seeds(0, 2), mode="random")
    with pytest.raises(ValueError, match=r"pieces must be \(B,\) = \(1,\) in 0..6"):
        afterstates(torch.zeros(1, 20, 10, dtype=torch.bool), torch.tensor([9]))


def test_effective_sample_size_of_the_games():
    from pgn.estimators.tetris_recurrent import _effective_size

    equal = torch.eye(3, dtype=torch.float64).expand(10, 3, 3)
    assert _effective_size(equal) == pytest.approx(10)
    one = torch.zeros(10, 3, 3, dtype=torch.float64)
    one[4] = torch.eye(3)
    assert _effective_size(one) == pytest.approx(1)


def test_traced_games_are_the_gibbs_games_and_play_refuses_traces():
    """The estimator's loop plays the kernel's Gibbs games, placement for placement (same pieces,
    same action noise), and the kernel's play points to it for traces."""
    seeds = game_seeds(19, 40)
    gibbs, traced = play(WEAK, seeds, mode="gibbs"), play_traced(WEAK, seeds)
    for field in ("lines", "placements", "evaluated", "capped"):
        assert np.array_equal(getattr(gibbs, field), getattr(traced, field))
    capped = play_traced(WEAK, seeds, max_placements=5)
    assert (capped.placements <= 5).all() and capped.capped.any()
    with pytest.raises(ValueError, match="tetris_traces.play_traced"):
        play(WEAK, seeds, mode="traces")
