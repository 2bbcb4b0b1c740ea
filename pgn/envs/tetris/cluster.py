"""Tetris games on a Ray cluster (issue 8, item 4; `env.backend=ray`).

The games of one call are split into chunks of consecutive games; each chunk is played on one
thread in a Ray worker by the function it is given (the numba kernel's pgn.envs.tetris.play, or
the traced games of pgn.estimators.tetris_traces.play_traced), and the chunks' outcomes are joined
in order. Every game is seeded on its own (game_seeds), so the outcome is bitwise the
local kernel's, whatever the chunk size, the number of workers or the order they finish in.

`connect(address, cpus)`: address None starts a local Ray of `cpus` CPUs in this process (the
default); otherwise it joins the cluster at `address` (`ray start --head` prints it; every node
needs pgn installed, as `pip install pgn` or the same editable checkout).
"""

from __future__ import annotations

import os
import socket
from collections.abc import Callable
from functools import cache

import numpy as np

from pgn.envs.tetris.games import Games


def connect(address: str | None, cpus: int) -> None:
    """Join (or start) the Ray cluster once per process."""
    try:
        import ray
    except ImportError:
        raise ImportError(
            "tetris: env.backend=ray needs ray (`pip install ray`, a pgn dependency)"
        ) from None
    if address is not None:
        _reachable(address)
    if ray.is_initialized():
        return
    if address is None:
        # Ray starts its workers at niceness 15 (RayConfig worker_niceness); a local Ray's
        # workers are the run's compute, not a background job, so they start at 0 here
        os.environ.setdefault("RAY_worker_niceness", "0")
        ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False)
    else:
        ray.init(address=address, log_to_driver=False)


def _reachable(address: str) -> None:
    """A host:port address must answer before Ray is asked to join it: Ray itself retries a
    wrong address for minutes. Other forms ("auto", "ray://...") are left to Ray."""
    host, _, port = address.rpartition(":")
    if not host or "/" in address or not port.isdigit():
        return
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except OSError as error:
        raise ValueError(
            f"tetris: env.ray_address={address!r}: no Ray head answers there ({error}); "
            "start one with `ray start --head` or use env.ray_address=null for a local Ray"
        ) from None


@cache
def _chunk_player():
    import ray

    @ray.remote(num_cpus=1)
    def play_chunk(player, weights: np.ndarray, seeds: np.ndarray) -> Games:
        return player(weights, seeds)

    return play_chunk


def play_on_ray(
    player: Callable[[np.ndarray, np.ndarray], Games],
    weights,
    seeds: np.ndarray,
    *,
    chunk_games: int,
    done: Callable[[int], None] | None = None,
) -> Games:
    """player(weights, seeds) -> Games (a picklable function of one thread: the kernel's play or
    the estimator's play_traced with the rules bound) with the games (G = len(seeds)) spread over
    the cluster `chunk_games` at a time; done(n) is called as each chunk of n games comes back."""
    import ray

    if chunk_games < 1:
        raise ValueError(f"tetris: chunk_games must be >= 1, got {chunk_games}")
    remote = _chunk_player()
    shared = ray.put(np.ascontiguousarray(np.asarray(weights, dtype=np.float64)))
    starts = range(0, len(seeds), chunk_games)
    futures = [remote.remote(player, shared, seeds[a : a + chunk_games]) for a in starts]
    order = {future: i for i, future in enumerate(futures)}
    parts, pending = [None] * len(futures), list(futures)
    while pending:
        finished, pending = ray.wait(pending, num_returns=1)
        for future in finished:
            parts[order[future]] = ray.get(future)
            if done is not None:
                done(len(parts[order[future]].lines))
    return Games.joined(parts)
