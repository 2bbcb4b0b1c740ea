"""env.backend=ray (issue 8, item 4): Tetris games in chunks on a local Ray of 2 CPUs are bitwise
the local kernel's, alone and through the trainer; a resumed run may change backend."""

import dataclasses
from functools import partial

import numpy as np
import pytest
import ray

from pgn.envs.tetris import game_seeds, play
from pgn.envs.tetris.cluster import connect, play_on_ray
from pgn.estimators.tetris_traces import play_traced
from pgn.trainer.loop import train
from tests.test_tetris_train import TINY
from tests.test_train import config, history

WEIGHTS = np.array([0.0] * 10 + [-1.0] * 9 + [-1.0, -4.0])  # about 100 lines a game
RULES = {"feature_set": "bertsekas", "width": 10, "height": 20, "max_placements": 0}


@pytest.fixture(scope="module")
def local_ray():
    connect(None, 2)
    yield
    ray.shutdown()


@pytest.mark.parametrize("mode", ["traces", "gibbs"])
def test_games_on_ray_are_bitwise_the_local_kernels(local_ray, mode):
    """23 games in chunks of 5 (the last short), reported as they finish: every field of every
    game equal to the local kernel's (the estimator's, traced) on 2 threads."""
    seeds = game_seeds(7, 23)
    if mode == "traces":
        player = partial(play_traced, **RULES)
    else:
        player = partial(play, mode=mode, **RULES)
    local = player(WEIGHTS, seeds, threads=2)
    counted = []
    remote = play_on_ray(partial(player, threads=1), WEIGHTS, seeds, chunk_games=5,
                         done=counted.append)  # fmt: skip
    assert sorted(counted) == [3, 5, 5, 5, 5]
    for field in dataclasses.fields(local):
        np.testing.assert_array_equal(getattr(remote, field.name), getattr(local, field.name))


def test_a_tetris_run_on_ray_is_bitwise_the_local_run_and_resumes_locally(local_ray, tmp_path):
    ray_run = [*TINY, "env.backend=ray", "env.chunk_games=7"]
    train(config(*ray_run), tmp_path / "ray")
    train(config(*TINY), tmp_path / "local")
    assert history(tmp_path / "ray") == history(tmp_path / "local")
    # the backend changes no number: a ray run resumes on the local kernel
    train(config(*TINY, "iterations=5", "resume=true"), tmp_path / "ray")
    train(config(*TINY, "iterations=5"), tmp_path / "local5")
    assert history(tmp_path / "ray") == history(tmp_path / "local5")


def test_a_local_rays_workers_run_at_normal_priority(local_ray):
    """Ray's default worker niceness is 15; the local Ray pgn starts keeps its workers at 0."""
    import os

    niceness = ray.remote(lambda: os.nice(0))
    assert ray.get([niceness.remote() for _ in range(2)]) == [0, 0]


def test_a_ray_address_nobody_answers_is_named(tmp_path):
    """Port 1 on this host refuses at once; Ray itself would retry for minutes."""
    from pgn.trainer.config import ConfigError

    with pytest.raises(ConfigError, match="env.ray_address='127.0.0.1:1': no Ray head answers"):
        train(config(*TINY, "env.backend=ray", "env.ray_address='127.0.0.1:1'"), tmp_path)
