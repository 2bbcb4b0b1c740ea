"""The console scripts `pgn` and `pgn-tetris`. A Ctrl-C while a command's modules import (torch
alone takes about 2 s) is held until the imports finish, since a library that swallows a
KeyboardInterrupt mid-import leaves a half-built module behind (numpy.linalg did); the command
then ends with one line and exit code 130, as it does for a Ctrl-C later in its start-up."""

from __future__ import annotations

import signal
import sys
from importlib import import_module

STOPPED = "interrupted before the run began; nothing was written"


def _guarded(module: str) -> None:
    pending = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: pending.append(signum))
    try:
        command = import_module(module).main
    finally:
        signal.signal(signal.SIGINT, previous)
    if pending:
        print(STOPPED, file=sys.stderr)
        raise SystemExit(130)
    try:
        code = command()
    except KeyboardInterrupt:
        print(STOPPED, file=sys.stderr)
        code = 130
    raise SystemExit(code)


def pgn() -> None:
    _guarded("pgn.trainer.cli")


def pgn_tetris() -> None:
    _guarded("pgn.trainer.tetris_cli")
