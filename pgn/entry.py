"""The console scripts `pgn` and `pgn-tetris`: each imports its command inside a guard, so a
Ctrl-C at any moment of start-up (torch alone takes about 2 s to import) ends with one line and
exit code 130, not a traceback."""

from __future__ import annotations

import sys


def _guarded(module: str) -> None:
    try:
        from importlib import import_module

        code = import_module(module).main()
    except KeyboardInterrupt:
        print("interrupted before the run began; nothing was written", file=sys.stderr)
        code = 130
    raise SystemExit(code)


def pgn() -> None:
    _guarded("pgn.cli")


def pgn_tetris() -> None:
    _guarded("pgn.tetris_cli")
