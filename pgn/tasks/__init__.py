"""Tasks bind an environment, a policy and an estimator into what the trainer needs."""

from pgn.tasks.batch import build_batch
from pgn.tasks.task import Task, TaskContext, build_task

__all__ = ["Task", "TaskContext", "build_batch", "build_task"]
