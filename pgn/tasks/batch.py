"""A Batch: the tasks of the lanes of one lockstep training job (pgn.trainer.loop runs seeds.lanes
repetitions of one configuration side by side), estimated and evaluated together.

estimate  (lanes, params (n, d), seeds) -> n Statistics: lane lanes[j] at params[j]
evaluate  (lanes, points (n, d), seeds) -> n Evaluations, for the step rules

`Batch.of(tasks)` calls each lane's task in turn; a task whose instances batch (the arm: one
compiled pass over all of them) builds its own (pgn.tasks.arm.batch), and must give every lane
the numbers its task alone would give, bit for bit (tested).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from pgn.core.statistics import Statistics
from pgn.steps.base import Evaluation
from pgn.tasks.registry import environment
from pgn.tasks.task import Task


@dataclass(frozen=True)
class Batch:
    tasks: tuple[Task, ...]
    estimate: Callable[[list[int], torch.Tensor, list[int]], list[Statistics]]
    evaluate: Callable[[list[int], torch.Tensor, list], list[Evaluation]]

    @staticmethod
    def of(tasks: list[Task]) -> Batch:
        """Each lane's own task, one after another."""

        def estimate(lanes, params, seeds):
            return [tasks[i].estimate(p, s) for i, p, s in zip(lanes, params, seeds, strict=True)]

        def evaluate(lanes, points, seeds):
            return [tasks[i].evaluate(p, s) for i, p, s in zip(lanes, points, seeds, strict=True)]

        return Batch(tuple(tasks), estimate, evaluate)


def build_batch(env_config, tasks: list[Task], needs: frozenset, needs_slope: bool = True):
    """The lanes' tasks as one Batch: the environment module's own `batch` where it has one (the
    arm's instances in one compiled pass, computing only what the direction needs and slopes at
    line-search trials only if the search uses them), else lane by lane."""
    batch = getattr(environment(env_config.name), "batch", None)
    return Batch.of(tasks) if batch is None else batch(tasks, needs, needs_slope)
