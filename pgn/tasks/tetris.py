"""Tetris with a Gibbs policy over afterstate features (supplement 6.6)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from functools import partial
from typing import ClassVar

import torch
from tqdm import tqdm

from pgn.core.errors import ConfigError
from pgn.core.standard_error import mean_and_stderr
from pgn.envs.tetris.cluster import connect, play_on_ray
from pgn.envs.tetris.games import Games, game_seeds, n_features, play
from pgn.estimators.tetris_recurrent import games_statistics
from pgn.estimators.tetris_traces import play_traced
from pgn.steps.base import sampled
from pgn.tasks.task import Task, TaskContext


@dataclass
class TetrisEnvConfig:
    """env=tetris: Tetris W x H with a Gibbs policy over afterstate features (Bertsekas-Tsitsiklis
    or Dellacherie)."""

    # where and how the games are played changes no outcome (games are seeded per game; tested)
    HARMLESS: ClassVar = ("threads", "backend", "ray_address", "ray_cpus", "chunk_games")

    name: str = "tetris"
    width: int = 10  # board columns
    height: int = 20  # board rows
    features: str = "bertsekas"  # bertsekas (2W + 1) | dellacherie (6)
    direction_games: int = 1000  # complete games per direction estimate (Algorithm 1)
    evaluation_games: int = 1000  # games per step size of the step-size set
    final_games: int = 1000  # fresh games that evaluate the final policy (Gibbs and greedy)
    initial: list[float] = field(default_factory=list)  # w0; empty: -1 on holes, 0 elsewhere
    max_placements: int = 0  # cap on a game's placements (0: none; a capped game is biased)
    threads: int = 1  # numba threads playing the games (backend local)
    backend: str = "local"  # local (numba threads here) | ray (chunks on a Ray cluster)
    ray_address: str | None = None  # backend ray: the cluster; None starts a local Ray
    ray_cpus: int = 2  # backend ray, local Ray only: its CPUs (one game chunk each)
    chunk_games: int = 100  # backend ray: games a Ray task plays


CONFIG = TetrisEnvConfig
FINAL_SAMPLES = "final_games"  # the key `pgn evaluate --episodes` sets
# the streamed estimator keeps no samples (no EM) and no Hessian
# the streamed estimator (supplement Algorithm 1): no EM samples, no Hessian H
PROVIDES = frozenset({"h2", "d2", "fisher", "h1"})


def check(env: TetrisEnvConfig, cfg, checks) -> None:
    """env's ranges (pgn.trainer.config.Checks names the key that fails)."""
    checks.require("env.width", 4 <= env.width <= 30, "must lie in [4, 30]")
    checks.require("env.height", 4 <= env.height <= 58, "must lie in [4, 58]")
    checks.require(
        "env.features",
        env.features in ("bertsekas", "dellacherie"),
        "bertsekas or dellacherie",
    )
    for key in ("direction_games", "evaluation_games", "final_games"):
        checks.require(f"env.{key}", getattr(env, key) >= 2, "must be >= 2")
    checks.require("env.max_placements", env.max_placements >= 0, "must be >= 0")
    checks.require("env.backend", env.backend in ("local", "ray"), "local or ray")
    checks.require("env.ray_cpus", env.ray_cpus >= 1, "must be >= 1")
    checks.require("env.chunk_games", env.chunk_games >= 1, "must be >= 1")
    cores = os.cpu_count() or 1
    checks.require(
        "env.threads", 1 <= env.threads <= cores, f"must lie in [1, {cores}] (the cores)"
    )
    expected = 2 * env.width + 1 if env.features == "bertsekas" else 6
    checks.require(
        "env.initial",
        len(env.initial) in (0, expected),
        f"needs {expected} weights for {env.features} features (or none)",
    )
    checks.sampled("Tetris", "step=step_set")


HOLES = {"bertsekas": -1, "dellacherie": 4}  # index of the holes feature


def initial_weights(env) -> torch.Tensor:
    """env.initial if given, else -1 on holes and 0 elsewhere: a weak start (about 1.1 lines
    per game under Gibbs play with BT features on 10 x 20) that leaves the learning to do."""
    d = n_features(env.features, env.width)
    if env.initial:
        if len(env.initial) != d:
            raise ValueError(
                f"env.initial has {len(env.initial)} weights, {env.features} features on width "
                f"{env.width} need {d}"
            )
        return torch.tensor(list(env.initial), dtype=torch.float64)
    weights = torch.zeros(d, dtype=torch.float64)
    weights[HOLES[env.features]] = -1.0
    return weights


def _games(env: TetrisEnvConfig, progress: bool):
    """(params, seed, n, mode) -> Games: n games of the policy, seeded from `seed`, in `mode`
    (traces for the estimator, gibbs or greedy), here on env.threads numba threads or on Ray;
    with `progress`, a bar over the games, played in 20 chunks (games are seeded one by one, so
    the chunks change no outcome)."""
    rules = {
        "feature_set": env.features,
        "width": env.width,
        "height": env.height,
        "max_placements": env.max_placements,
    }

    def player(mode: str, threads: int):
        """(weights, seeds) -> Games: the estimator's traced games, or the kernel's."""
        if mode == "traces":
            return partial(play_traced, threads=threads, **rules)
        return partial(play, mode=mode, threads=threads, **rules)

    def games(params: torch.Tensor, seed: int, n: int, mode: str):
        seeds, weights = game_seeds(seed, n), params.numpy()
        bar = tqdm(total=n, desc=f"{mode} games", unit="game", leave=False, position=1,
                   disable=not progress)  # fmt: skip
        with bar:
            if env.backend == "ray":
                return play_on_ray(player(mode, 1), weights, seeds, chunk_games=env.chunk_games,
                                   done=bar.update)  # fmt: skip
            here = player(mode, env.threads)
            if not progress:
                return here(weights, seeds)
            chunk, parts = max(1, math.ceil(n / 20)), []
            for first in range(0, n, chunk):
                part = seeds[first : first + chunk]
                parts.append(here(weights, part))
                bar.update(len(part))
            return Games.joined(parts)

    return games


def task(env: TetrisEnvConfig, context: TaskContext) -> Task:
    """The Tetris task; context.progress: a second bar over each batch of games."""
    if env.backend == "ray":
        try:
            connect(env.ray_address, env.ray_cpus)
        except ValueError as error:
            raise ConfigError(f"config: {error}") from None
    games = _games(env, context.progress)

    def estimate(params, seed):
        return games_statistics(games(params, seed, env.direction_games, "traces"))

    def evaluate(params, seed):
        played = games(params, seed, env.evaluation_games, "gibbs")
        return sampled(played.lines, int(played.placements.sum()))

    def final(params, seed):
        out = {}
        for mode in ("gibbs", "greedy"):
            played = games(params, seed, env.final_games, mode)
            mean, stderr = mean_and_stderr(played.lines)
            out[f"{mode}_lines_per_game"], out[f"{mode}_lines_stderr"] = mean, stderr
        return {"objective": out["gibbs_lines_per_game"], **out}

    return Task(
        initial=initial_weights(env),
        estimate=estimate,
        evaluate=evaluate,
        exact=None,
        final=final,
        diagnose=True,  # issue 8: are the directions distinguishable from 200-1,000 games?
    )
