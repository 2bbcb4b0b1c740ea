"""A component's options: the config dataclass that a direction, a step rule or an environment
declares, registered with Hydra's ConfigStore as its config group's schema (pgn.trainer.config).

The dataclass is the one place of the component's keys, their defaults and their checks: `check`
runs when the trainer types the config (OmegaConf.to_object calls __post_init__), and every real
value, alone or in a list, must be finite first (inf and nan pass range checks like `> 0`). Its
class attributes say how its keys bear on a run's identity (pgn.trainer.loop refuses to resume a
checkpoint under a config that would change its numbers):
    HARMLESS  keys that change no number (a thread count, a backend): they may differ on resume;
    ADDED     keys added after runs were written, whose default reproduces those runs: a
              checkpoint that lacks one resumes while the run keeps the default;
    FORMER    keys added after runs were written whose default does not reproduce them, with
              the value that does: a checkpoint that lacks one has that value (`pgn resume`
              fills it in; a run under the new default is refused, the key named).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import ClassVar

from pgn.core.errors import ConfigError


@dataclass
class Options:
    """Options of one component of config group GROUP; `name` selects the component."""

    GROUP: ClassVar[str] = ""
    HARMLESS: ClassVar[tuple[str, ...]] = ()
    ADDED: ClassVar[tuple[str, ...]] = ()
    FORMER: ClassVar[dict] = {}

    name: str = ""

    def __post_init__(self):
        for item in fields(self):
            value = getattr(self, item.name)
            items = list(value) if isinstance(value, list | tuple) else [value]
            if any(isinstance(v, float) and not math.isfinite(v) for v in items):
                self.fail(item.name, value, "must be finite")
        self.check()

    def check(self) -> None:
        """The ranges of the component's keys (self.require for each); none by default."""

    def require(self, key: str, ok: bool, requirement: str) -> None:
        if not ok:
            self.fail(key, getattr(self, key), requirement)

    def fail(self, key: str, value, requirement: str):
        raise ConfigError(f"config: {self.GROUP}.{key}={value!r} is invalid: {requirement}")

    def arguments(self) -> dict:
        """The keyword arguments the component is built with: every key but `name`."""
        return {item.name: getattr(self, item.name) for item in fields(self) if item.name != "name"}
