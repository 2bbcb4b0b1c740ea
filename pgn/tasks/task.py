"""A Task: the problem one training run optimises, built from the typed env config.

initial    (d,) the starting parameters
estimate   (params, seed) -> Statistics, the direction's input
evaluate   (params, seed | None) -> Evaluation, for step rules (seed None: deterministic)
exact      params -> float, the exact objective where it is known, else None
final      (params, seed) -> {name: float, "objective": ...}: the final policy evaluated on
           fresh seeds (the evaluation stream, never a training seed), or None
frozen     iteration k -> the indices of the parameters held fixed at k (LongTensor), or None
deterministic  estimate's objective and evaluate's score are exact and bitwise equal, with no
           seed: the trainer hands U(w_k) to the step rule and takes U(w_k+1) from it
diagnose   log how the directions agree on each iteration's statistics
           (pgn.directions.agreement: angles, -H2 against the Fisher)
instance   the problem instance, for tasks whose lanes batch (pgn.tasks.batch), else None
close      () -> None: release what the task holds (env=gymnasium's vector environment and,
           async, its processes); the trainer calls it when the run ends, however it ends
state      () -> dict of tensors and plain values: what the task learns as it runs (the step
           estimator's critic and its optimiser), written into every checkpoint, or None
restore    (dict) -> None: put back a state that `state` gave, when a run resumes
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from pgn.core.statistics import Statistics
from pgn.steps.base import Evaluation
from pgn.tasks.registry import environment


@dataclass(frozen=True)
class Task:
    initial: torch.Tensor
    estimate: Callable[[torch.Tensor, int], Statistics]
    evaluate: Callable[[torch.Tensor, int | None], Evaluation]
    exact: Callable[[torch.Tensor], float] | None
    final: Callable[[torch.Tensor, int], dict] | None = None
    frozen: Callable[[int], torch.Tensor | None] | None = None
    deterministic: bool = False
    diagnose: bool = False
    instance: object | None = None
    close: Callable[[], None] | None = None
    state: Callable[[], dict] | None = None
    restore: Callable[[dict], None] | None = None


@dataclass(frozen=True)
class TaskContext:
    """What a task builder gets besides its env config: the repetition's problem and init seeds,
    the Statistics fields the direction reads (pgn.core.statistics.needs; the arm computes only
    those), whether to show a bar inside an iteration (Tetris's games), and the network policy's
    config (pgn.trainer.config.PolicyConfig; env=gymnasium)."""

    problem_seed: int
    init_seed: int
    needs: frozenset = frozenset()
    progress: bool = False
    policy: object = None


def build_task(env_config, context: TaskContext) -> Task:
    """The task of env_config.name's module (pgn.tasks.registry): its `task(env, context)`."""
    return environment(env_config.name).task(env_config, context)
