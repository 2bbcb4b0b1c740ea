"""Tetris simulator throughput (issue 3): placements/s and afterstate evaluations/s for Gibbs
play, Gibbs play with Algorithm 1's traces, and greedy play; the second core; and the wall time
of one full paper iteration (1000 direction games + 10 x 1000 line-search games)."""

from __future__ import annotations

import time
from functools import partial

import numpy as np

from benches.common import interleaved
from pgn.envs.tetris import game_seeds, play
from pgn.estimators.tetris_traces import play_traced

# (|dh| -1, max height -1, holes -4): about 100 lines per game under Gibbs play
MEDIOCRE = np.array([0.0] * 10 + [-1.0] * 9 + [-1.0, -4.0])
# learned by `pgn experiment=tetris_small optimiser=natural seeds.repetition=1` (12 iterations)
LEARNED = np.array(
    [0.988, -2.716, -2.371, -2.268, 0.037, -3.399, -2.581, -0.991, -3.975, 0.18, -4.544, -4.051,
     -2.965, -2.606, -2.321, -2.683, -3.513, -1.438, -2.13, -1.392, -15.546]
)  # fmt: skip
MDPTETRIS = 174_000  # placements/s of the C reference, measured on this machine kind


def _rates(
    weights, games: int, threads: int, repeats: int = 9, modes=("gibbs", "traces", "greedy")
) -> dict[str, tuple]:
    """(placements/s, afterstates/s, lines/game) per mode, the modes interleaved."""
    seeds = game_seeds(1, games)
    results = {}

    def case(mode):
        def run():
            if mode == "traces":
                results[mode] = play_traced(weights, seeds, threads=threads)
            else:
                results[mode] = play(weights, seeds, mode=mode, threads=threads)

        return run

    seconds = interleaved({m: case(m) for m in modes}, repeats)
    return {
        m: (
            results[m].placements.sum() / s,
            results[m].evaluated.sum() / s,
            results[m].lines.mean(),
        )
        for m, s in seconds.items()
    }


def _iteration(weights, threads: int, player=None) -> tuple[float, float]:
    """Seconds of one paper iteration at these weights, and its placements; `player(weights,
    seeds, mode)` plays the games (default: the local kernel on `threads` threads)."""
    if player is None:
        player = lambda w, seeds, mode: (  # noqa: E731
            play_traced(w, seeds, threads=threads)
            if mode == "traces"
            else play(w, seeds, mode=mode, threads=threads)
        )
    start = time.perf_counter()
    placements = player(weights, game_seeds(2, 1000), "traces").placements.sum()
    for _ in range(10):  # one policy stands in for the ten step sizes
        placements += player(weights, game_seeds(3, 1000), "gibbs").placements.sum()
    return time.perf_counter() - start, float(placements)


RULES = {"feature_set": "bertsekas", "width": 10, "height": 20, "max_placements": 0}


def ray_rows() -> list[str]:
    """One paper iteration on a local Ray of 2 workers (chunks of 100 games) against the numba
    kernel on 2 threads, interleaved after a warm-up that starts the workers (issue 8): medians of
    3 at mediocre weights, one run each at learned ones (a minute apiece)."""
    import ray

    from pgn.envs.tetris.cluster import connect, play_on_ray

    connect(None, 2)
    on_ray = lambda w, seeds, mode: play_on_ray(  # noqa: E731
        partial(play_traced, **RULES) if mode == "traces" else partial(play, mode=mode, **RULES),
        w,
        seeds,
        chunk_games=100,
    )
    rows = [
        "| one paper iteration, 2 cores | seconds, numba 2 threads | seconds, Ray 2 workers "
        "| Ray / numba |",
        "|---|---|---|---|",
    ]
    for name, weights, repeats in (
        ("mediocre weights", MEDIOCRE, 3),
        ("learned weights", LEARNED, 1),
    ):
        seconds = interleaved(
            {"local": lambda w=weights: _iteration(w, 2), "ray": lambda w=weights: _iteration(
                w, 2, on_ray)},
            repeats,
        )  # fmt: skip
        rows.append(
            f"| {name} | {seconds['local']:.1f} | {seconds['ray']:.1f} "
            f"| {seconds['ray'] / seconds['local']:.2f} |"
        )
    ray.shutdown()
    return rows


def run() -> list[str]:
    play_traced(MEDIOCRE, game_seeds(0, 4))  # compile or load the cache
    one = _rates(MEDIOCRE, 400, threads=1)
    two = _rates(MEDIOCRE, 400, threads=2)
    rows = [
        "| play (BT features, 10 x 20, mediocre weights) | lines/game | placements/s, 1 thread "
        "| afterstates/s, 1 thread | x MDPTetris (174k) | placements/s, 2 threads "
        "| 2-thread speed-up |",
        "|---|---|---|---|---|---|---|",
    ]
    for mode in ("gibbs", "traces", "greedy"):
        p1, e1, lines = one[mode]
        p2 = two[mode][0]
        rows.append(
            f"| {mode} | {lines:.1f} | {p1:,.0f} | {e1:,.0f} | {p1 / MDPTETRIS:.2f} | {p2:,.0f} "
            f"| {p2 / p1:.2f} |"
        )
    learned = _rates(LEARNED, 40, threads=1, modes=("gibbs", "traces"))
    rows += [
        "",
        "| traces against plain Gibbs play (issue 8: at least 0.70), 1 thread, side by side "
        "| lines/game | Gibbs placements/s | traces placements/s | traces / Gibbs |",
        "|---|---|---|---|---|",
    ]
    for name, rates in (("mediocre weights", one), ("learned weights", learned)):
        rows.append(
            f"| {name} | {rates['gibbs'][2]:,.0f} | {rates['gibbs'][0]:,.0f} "
            f"| {rates['traces'][0]:,.0f} | {rates['traces'][0] / rates['gibbs'][0]:.2f} |"
        )
    rows += [
        "",
        "| one paper iteration (1,000 trace games + 10 x 1,000 Gibbs games) | Gibbs lines/game "
        "| placements | seconds, 1 thread | seconds, 2 threads |",
        "|---|---|---|---|---|",
    ]
    for name, weights in (("mediocre weights", MEDIOCRE), ("learned weights", LEARNED)):
        lines = play(weights, game_seeds(4, 200), mode="gibbs").lines.mean()
        s1, placements = _iteration(weights, 1)
        s2, _ = _iteration(weights, 2)
        rows.append(f"| {name} | {lines:,.0f} | {placements:,.0f} | {s1:.1f} | {s2:.1f} |")
    return [*rows, "", *ray_rows()]
