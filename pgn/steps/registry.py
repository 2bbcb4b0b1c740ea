"""The step rules the trainer builds by `step.name`: one registry, filled by each rule's own module
and open to a user's (`register`, docs/extending.md).

An entry holds how the rule is built from the step config and the run's length, the Statistics
fields it reads (a KL radius reads the Fisher; products suffice), and whether a run may be
resumed with more iterations than it started with (not under a schedule of the run's length).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Entry:
    build: Callable[[Any, int], Callable]  # (step config, iterations) -> the rule
    needs: frozenset = frozenset()
    extensible: bool = True


STEPS: dict[str, Entry] = {}


def register(
    name: str,
    build: Callable[[Any, int], Callable],
    *,
    needs: frozenset = frozenset(),
    extensible: bool = True,
) -> None:
    """Make `build(step, iterations)` the rule of step.name=name."""
    STEPS[name] = Entry(build, frozenset(needs), extensible)


def build(step, iterations: int):
    """The rule of the step config, for a run of `iterations`."""
    return STEPS[step.name].build(step, iterations)
