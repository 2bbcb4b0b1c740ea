"""Stopping a run between iterations on Ctrl-C (SIGINT) or a scheduler's SIGTERM."""

from __future__ import annotations

import signal
import sys
import threading


class Interrupted(KeyboardInterrupt):
    """The run stopped on a signal after writing its last iteration; `signum` names it."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class Interrupt:
    """Ctrl-C (SIGINT) or a scheduler's SIGTERM, taken between iterations: the first asks the run
    to stop once the current iteration is written (checkpoint, history, TensorBoard), so nothing
    is left half-written and no library is interrupted mid-call; a second one stops at once (the
    signal's default handler)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.asked = None  # the signal number, once one came
        self._previous = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._previous = {s: signal.signal(s, self._ask) for s in self.SIGNALS}
        return self

    def _ask(self, signum, frame):
        self.asked = signum
        signal.signal(
            signum, signal.default_int_handler if signum == signal.SIGINT else signal.SIG_DFL
        )
        name = "Ctrl-C" if signum == signal.SIGINT else signal.Signals(signum).name
        print(f"pgn: stopping after this iteration ({name} again to stop now)", file=sys.stderr)

    def check(self) -> None:
        if self.asked is not None:
            raise Interrupted(self.asked)

    def __exit__(self, *exc):
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        return False
