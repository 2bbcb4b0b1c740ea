"""MDPTetris feature files and `pgn-tetris`: the evaluation rule against MDPTetris's own score, the
file's features against pgn's feature sets game for game, the game-over ratings, the orientation
order, replay, the file parser's errors and the command line."""

import json
from pathlib import Path

import numpy as np
import pytest

from pgn.envs.tetris import game_seeds, placement_table, play, replay
from pgn.envs.tetris.pieces import ORIENTATIONS
from pgn.envs.tetris.policy_file import PolicyFileError, read
from pgn.trainer.loop import train
from pgn.trainer.tetris_cli import main
from tests.test_tetris_train import TINY
from tests.test_train import config

DATA = Path(__file__).parent / "data"
BERTSEKAS_INITIAL = DATA / "bertsekas_initial.dat"
MDPTETRIS_MEAN, MDPTETRIS_STDERR = 46.43, 0.10  # 50,000 games on 10 x 20 in MDPTetris (issue 8)


def write(tmp_path, text: str) -> Path:
    path = tmp_path / "policy.dat"
    path.write_text(text)
    return path


def file_play(path, seeds, **kw):
    spec = read(path)
    rules = {"reward_weight": spec.reward_weight, "overflow": spec.overflow}
    return play(spec.weights(10), seeds, mode="greedy", feature_set="all", **rules, **kw)


def test_bertsekas_initial_scores_as_in_mdptetris():
    """MDPTetris plays its bertsekas_initial file at 46.43 +- 0.10 lines per game over 50,000
    games; pgn's rule (the reward term, overflowing placements rated by their features, ties to
    the first in MDPTetris's orientation order) must agree within 3.5 combined standard errors.
    In pgn's earlier orientation order the same weights played 42.14 +- 0.14: with most weights
    0, ties decide; the reward term and the overflow rating move the mean by < 0.1 here."""
    lines = file_play(BERTSEKAS_INITIAL, game_seeds(0, 50_000), threads=2).lines
    mean, stderr = lines.mean(), lines.std(ddof=1) / np.sqrt(len(lines))
    combined = np.hypot(stderr, MDPTETRIS_STDERR)
    assert abs(mean - MDPTETRIS_MEAN) < 3.5 * combined, (mean, stderr)


def _file(features, reward=0, game_over=-1) -> str:
    pairs = "\n".join(f"{i} {float(w)!r}" for i, w in features)
    return f"{reward}\n{game_over}\n{len(features)}\n{pairs}\n"


def test_file_features_play_as_pgns_feature_sets_game_for_game(tmp_path):
    """A file naming the BT features (heights, differences, wall height, holes) or Dellacherie's
    six, with no reward and overflow as -infinity, is pgn's own greedy policy on those features:
    the same placements in every game (a wrong column or feature id changes the games)."""
    rng = np.random.default_rng(3)
    seeds = game_seeds(1, 60)
    bt = np.concatenate([rng.uniform(-1, 0.2, 19), [-2.0, -4.0]])  # heights, diffs, wall, holes
    ids = [8] * 10 + [9] * 9 + [7, 5]
    path = write(tmp_path, _file(list(zip(ids, bt, strict=True))))
    ours = file_play(path, seeds, record=300)
    theirs = play(bt, seeds, mode="greedy", record=300)
    np.testing.assert_array_equal(ours.slots, theirs.slots)
    assert ours.lines.sum() > 0
    dell = np.array([-1.0, 1.0, -1.0, -1.0, -4.0, -1.0])  # Dellacherie's weights
    path = write(tmp_path, _file(list(zip(range(1, 7), dell, strict=True))))
    ours = file_play(path, seeds, record=300, max_placements=300)
    theirs = play(
        dell, seeds, mode="greedy", feature_set="dellacherie", max_placements=300, record=300
    )
    np.testing.assert_array_equal(ours.slots, theirs.slots)
    assert ours.lines.sum() > 1000


def test_game_over_ratings(tmp_path):
    """Wall height -1: every legal placement scores below 0, so an overflowing one rated 0 wins as
    soon as one exists and games end sooner than with -infinity, while one rated by its features
    (wall height > 20) never beats a legal one. Wall height +1: the other way round."""
    seeds = game_seeds(2, 200)

    def lines(weight, rating):
        return file_play(write(tmp_path, _file([(7, weight)], game_over=rating)), seeds).lines

    for weight, sooner, same in ((-1.0, 0, 1), (1.0, 1, 0)):
        reference = lines(weight, -1)
        np.testing.assert_array_equal(lines(weight, same), reference)
        shorter = lines(weight, sooner)
        assert (shorter <= reference).all() and (shorter < reference).sum() > 20


def test_the_reward_term_counts_the_lines(tmp_path):
    """With no features a file's score is its reward: reward 0 ties everywhere and plays each
    piece's first legal slot (its first while column 0 is low); reward 1 takes the placement
    that clears the most lines."""
    seeds = game_seeds(3, 1000)
    idle = file_play(write(tmp_path, "0 -1 0"), seeds, record=3)
    assert np.isin(idle.slots, placement_table(10).start).all()
    greedy = file_play(write(tmp_path, "1 -1 0"), seeds)
    assert greedy.lines.sum() > 1.5 * idle.lines.sum()


def test_orientations_follow_mdptetris_order():
    """First orientations as the reference lists them; each next one turned 90 degrees CCW."""

    def shape(cells):
        r0, c0 = min(r for r, _ in cells), min(c for _, c in cells)
        return frozenset((r - r0, c - c0) for r, c in cells)

    def counter_clockwise(cells):  # (row, col) -> (col, -row) with row up, col right
        return shape([(c, -r) for r, c in cells])

    firsts = [shape(o[0]) for o in ORIENTATIONS]
    assert firsts[0] == {(0, 0), (1, 0), (2, 0), (3, 0)}  # I vertical
    assert firsts[2] == {(0, 0), (1, 0), (2, 0), (1, 1)}  # T, stem to the right
    assert all(max(r for r, _ in firsts[p]) == 2 for p in (3, 4))  # S, Z vertical
    assert firsts[5] == {(1, 0), (1, 1), (1, 2), (0, 0)}  # L flat, single cell left, below
    assert firsts[6] == {(0, 0), (0, 1), (0, 2), (1, 0)}  # J flat, single cell left, above
    for orientations in ORIENTATIONS:
        for a, b in zip(orientations, orientations[1:] + orientations[:1], strict=True):
            assert counter_clockwise(a) == shape(b)


def test_replay_rebuilds_the_logged_game():
    """The replayed boards hold 4 P - W L cells after P placements that cleared L lines."""
    played = play(np.r_[np.zeros(19), -1.0, -1.0], game_seeds(4, 3), mode="gibbs", record=400)
    for g in range(3):
        boards = replay(played.slots[g], 10, 20)
        assert len(boards) == played.placements[g] + 1
        assert boards[-1].sum() == 4 * played.placements[g] - 10 * played.lines[g]


@pytest.mark.parametrize(
    "text, message",
    [
        ("2 1 0", "reward id must be 0 or 1, got 2"),
        ("1 1 1 12 -1", "feature 1 has id 12"),
        ("1 1 2 5 -1", "ends after 5 values, expected feature 2's id"),
        ("1 1 1 5 x", "feature 1's weight must be float, got 'x'"),
        ("1 1 1 5 -1 7", "1 values after the 1 features declared"),
        ("1 nan 0", "the game-over evaluation must be finite"),
        ("1 1 11 " + "8 0 " * 11, "feature 8 \\(column height\\) appears 11 times"),
    ],
)
def test_bad_policy_files_are_named(tmp_path, text, message):
    with pytest.raises(PolicyFileError, match=message):
        read(write(tmp_path, text)).weights(10)


def test_play_command_prints_json(capsys):
    assert main(["play", str(BERTSEKAS_INITIAL), "--games", "300", "--seed", "5", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["games"] == 300 and {"mean_lines", "stderr", "placements_per_s"} <= set(result)
    lines = file_play(BERTSEKAS_INITIAL, game_seeds(5, 300)).lines
    assert result["mean_lines"] == lines.mean()


def test_play_command_names_bad_input(tmp_path, capsys):
    assert main(["play", str(tmp_path / "missing.dat")]) == 2
    assert "cannot read policy file" in capsys.readouterr().err
    assert main(["play", str(BERTSEKAS_INITIAL), "--games", "1"]) == 2
    assert "--games: 1 is invalid: it must be >= 2" in capsys.readouterr().err


def test_watch_a_run_and_a_file(tmp_path, capsys):
    train(config(*TINY), tmp_path / "run")
    png = tmp_path / "strip.png"
    assert main(["watch", str(tmp_path / "run"), "--placements", "40", "--png", str(png)]) == 0
    assert png.stat().st_size > 0
    assert "(final)" in capsys.readouterr().out
    assert main(["watch", str(BERTSEKAS_INITIAL), "--mode", "gibbs"]) == 2
    assert "a feature file is a greedy policy" in capsys.readouterr().err
