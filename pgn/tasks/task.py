"""A Task: the problem one training run optimises, built from the typed env config.

initial        (d,) the starting parameters
estimate       (params, seed) -> Statistics, the direction's input
evaluate       (params, seed | None) -> float, for step rules (seed None: deterministic)
exact          params -> float, the exact objective where it is known, else None
samples_per_evaluation   state-action samples one `evaluate` call draws (0: deterministic)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from pgn.statistics import Statistics


@dataclass(frozen=True)
class Task:
    initial: torch.Tensor
    estimate: Callable[[torch.Tensor, int], Statistics]
    evaluate: Callable[[torch.Tensor, int | None], float]
    exact: Callable[[torch.Tensor], float] | None
    samples_per_evaluation: int


def build_task(env_config, problem_seed: int, init_seed: int) -> Task:
    if env_config.name == "tabular":
        from pgn.tasks.tabular import tabular_task

        return tabular_task(env_config, problem_seed, init_seed)
    raise ValueError(f"no task for env.name={env_config.name!r}")
