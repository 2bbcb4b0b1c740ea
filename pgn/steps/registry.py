"""The step rules the trainer builds by `step.name`: one registry, filled by each rule's own module
and open to a user's (`register`, docs/extending.md).

An entry holds the rule's options (a StepOptions dataclass: the `step` group's schema for it,
which builds the rule for a run's length), the Statistics fields it reads (a KL radius reads the
Fisher; products suffice), and whether a run may be resumed with more iterations than it started
with (not under a schedule of the run's length).
"""

from __future__ import annotations

import typing
from collections.abc import Callable
from dataclasses import MISSING, dataclass, fields, make_dataclass

from pgn.core.errors import ConfigError
from pgn.core.options import Options


@dataclass
class StepOptions(Options):
    """A step rule's keys; `build` makes the rule. The rule's own constructor checks its ranges
    (a rule built in Python is checked too), so `check` builds it once and names the group."""

    GROUP = "step"

    def build(self, iterations: int) -> Callable:
        """The rule, for a run of `iterations`."""
        raise NotImplementedError

    def check(self) -> None:
        try:
            self.build(1)
        except ValueError as error:
            raise ConfigError(f"config: step={self.name} is invalid: {error}") from None


def options_for(
    rule: type, doc: str, added: tuple[str, ...] = (), former: dict | None = None
) -> type[StepOptions]:
    """The StepOptions of a rule that is a dataclass with a default for every field: its fields
    are the options' keys (one list of keys and defaults), and `build` is rule(**keys); `added`
    its ADDED keys and `former` its FORMER ones (pgn.core.options)."""
    hints = typing.get_type_hints(rule)
    keys = []
    for item in fields(rule):
        if item.default is MISSING:
            raise ValueError(f"options_for: {rule.__name__}.{item.name} has no default")
        keys.append((item.name, hints[item.name], item.default))
    build = lambda self, iterations: rule(**self.arguments())  # noqa: E731
    options = make_dataclass(
        f"{rule.__name__}Options", keys, bases=(StepOptions,), namespace={"build": build}
    )
    options.__doc__, options.__module__, options.ADDED = doc, rule.__module__, added
    options.FORMER = dict(former or {})
    return options


@dataclass(frozen=True)
class Entry:
    options: type[StepOptions]
    needs: frozenset = frozenset()
    extensible: bool = True


STEPS: dict[str, Entry] = {}


def register(
    name: str,
    options: type[StepOptions],
    *,
    needs: frozenset = frozenset(),
    extensible: bool = True,
) -> None:
    """Make `options(name=name, ...).build(iterations)` the rule of step=name."""
    STEPS[name] = Entry(options, frozenset(needs), extensible)


def build(step: StepOptions, iterations: int):
    """The rule of the typed step options, for a run of `iterations`."""
    return step.build(iterations)
