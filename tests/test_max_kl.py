"""pgn.experiments.max_kl (issue 23, item 4): the radius rule on known scores."""

import pytest

from pgn.experiments import max_kl


def rows(score, envs=("CartPole-v1", "Acrobot-v1")):
    """Tuning rows whose return is score(env, direction, max_kl, seed)."""
    return [{"env": e, "method": max_kl.label(d, v), "seed": s, "return": score(e, d, v, s)}
            for e in envs for d in max_kl.DIRECTIONS for v in max_kl.CANDIDATES
            for s in max_kl.SEEDS]  # fmt: skip


def test_the_lowest_mean_rank_is_chosen_from_the_mean_over_seeds():
    """0.03 is best everywhere but on one seed of one pair, whose mean still favours it."""

    def score(e, d, v, s):
        if e == "CartPole-v1" and d == max_kl.DIRECTIONS[0] and s == max_kl.SEEDS[0]:
            return {0.003: 10.0, 0.01: 0.0, 0.03: 8.0}[v]  # seed 0 alone would rank 0.003 first
        return {0.003: 0.0, 0.01: 1.0, 0.03: 5.0}[v]

    chosen, ranks, scores = max_kl.choose(rows(score))
    assert chosen == 0.03
    assert list(scores[("CartPole-v1", max_kl.DIRECTIONS[0])]) == [5.0, 0.5, 6.5]
    assert list(ranks[("Acrobot-v1", max_kl.DIRECTIONS[1])]) == [3.0, 2.0, 1.0]


def test_a_tie_in_mean_rank_goes_to_the_radius_nearest_trpos():
    """0.03 best on one environment and 0.003 on the other, 0.01 second on both: every mean rank
    is 2, and the tie goes to 0.01."""

    def score(e, d, v, s):
        order = [0.003, 0.01, 0.03] if e == "CartPole-v1" else [0.03, 0.01, 0.003]
        return float(order.index(v))

    assert max_kl.choose(rows(score))[0] == 0.01


def test_a_missing_run_is_named():
    listed = rows(lambda e, d, v, s: 1.0)[1:]
    with pytest.raises(ValueError, match="has 1 runs, not 2"):
        max_kl.choose(listed)


def test_a_variants_label_runs_its_method_at_that_radius():
    from pgn.experiments import compare

    direction = max_kl.DIRECTIONS[1]
    overrides = compare.pgn_overrides(max_kl.label(direction, 0.03))
    assert overrides == [*compare.PGN[direction], "step.max_kl=0.03"]
    assert compare.pgn_overrides("TRPO") is None and compare.pgn_overrides("nonsense") is None
