"""An experiment's wall time, kept across the invocations that work on its directory (a killed
comparison resumes), so that its report states the time the whole experiment took."""

from __future__ import annotations

import json
import time
from pathlib import Path


class WallClock:
    """The wall time of every invocation that worked on an experiment's directory, resumed ones
    included, kept in `path` (seconds, JSON): what earlier invocations wrote plus this one's
    time since the clock was made. write() is called after each finished run and when the
    invocation ends, however it ends, so a killed, failed or interrupted invocation keeps its
    time up to its last finished run at least."""

    def __init__(self, path: Path):
        self.path, self.begun = path, time.perf_counter()
        self.before = json.loads(path.read_text()) if path.exists() else 0.0

    def write(self) -> float:
        """Write the total so far (atomically) and return it."""
        total = self.before + time.perf_counter() - self.begun
        self.path.parent.mkdir(parents=True, exist_ok=True)
        temporary = self.path.with_name(self.path.name + ".tmp")
        temporary.write_text(json.dumps(total))
        temporary.replace(self.path)
        return total
