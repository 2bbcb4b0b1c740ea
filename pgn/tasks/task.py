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
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from pgn.statistics import Statistics
from pgn.steps.base import Evaluation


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


def build_task(
    env_config,
    problem_seed: int,
    init_seed: int,
    needs_hessian: bool,
    progress: bool = False,
    needs_h1: bool = False,
    policy_config=None,
) -> Task:
    """The task for env_config.name; needs_hessian: whether the optimiser uses stats.hessian
    (only Newton's method), which costs several gradients where it is not free; needs_h1: the
    same for H1' (the Gauss-Newton methods; an O(H^2) pass on the arm); progress: show
    a bar over the games of a Tetris iteration (the one task whose iterations take minutes);
    policy_config: env=gymnasium's network (pgn.config.PolicyConfig)."""
    if env_config.name == "tabular":
        from pgn.tasks.tabular import tabular_task

        return tabular_task(env_config, problem_seed, init_seed)
    if env_config.name == "arm":
        from pgn.tasks.arm import arm_task

        return arm_task(env_config, problem_seed, init_seed, needs_hessian, needs_h1)
    if env_config.name == "nonlinear":
        from pgn.tasks.nonlinear import nonlinear_task

        return nonlinear_task(env_config, init_seed)
    if env_config.name == "tetris":
        from pgn.tasks.tetris import tetris_task

        return tetris_task(env_config, progress)
    if env_config.name == "gymnasium":
        from pgn.tasks.gymnasium import gymnasium_task

        return gymnasium_task(env_config, policy_config, init_seed)
    raise ValueError(f"no task for env.name={env_config.name!r}")


def build_batch(env_config, tasks: list[Task], needs: frozenset, needs_slope: bool = True):
    """The lanes' tasks as one Batch (pgn.tasks.batch): the arm's instances in one compiled
    pass, computing only what the direction needs (pgn.statistics.needs) and slopes at
    line-search trials only if the search uses them; any other task lane by lane."""
    from pgn.tasks.batch import Batch

    if env_config.name == "arm":
        from pgn.tasks.arm import arm_batch

        return arm_batch(tasks, needs, needs_slope)
    return Batch.of(tasks)
