"""A sweep-level progress bar: the one line a multirun shows (conf/config.yaml registers it as a
Hydra callback). Parallel jobs write no bars of their own (pgn.trainer.cli), so nothing interleaves.

The bar lives in the launching process and counts the runs under hydra.sweep.dir that have
written summary.json (a resumed sweep starts from those already finished), out of the jobs the
sweep's overrides expand to.
"""

from __future__ import annotations

import sys
import threading
from pathlib import Path

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.experimental.callback import Callback
from tqdm import tqdm

POLL_SECONDS = 2.0


def sweep_size(task_overrides: list[str]) -> int:
    """How many jobs Hydra's basic sweeper makes of these command-line overrides."""
    overrides = OverridesParser.create().parse_overrides(task_overrides)
    return sum(len(batch) for batch in BasicSweeper.split_arguments(overrides, None))


def finished_runs(sweep_dir: Path) -> int:
    return sum(1 for _ in sweep_dir.rglob("summary.json")) if sweep_dir.exists() else 0


# the watcher thread and its stop flag live here, not on the callback: the joblib launcher pickles
# the callbacks to its workers, and a thread does not pickle
_watcher: dict[str, object] = {}


def _watch(sweep_dir: Path, total: int, stop: threading.Event) -> None:
    with tqdm(total=total, desc="sweep", unit="run", dynamic_ncols=True) as bar:
        while not stop.wait(POLL_SECONDS):
            bar.update(min(finished_runs(sweep_dir), total) - bar.n)
        bar.update(min(finished_runs(sweep_dir), total) - bar.n)


class SweepProgress(Callback):
    def on_multirun_start(self, config, **kwargs) -> None:
        if not config.get("progress", False) or not sys.stderr.isatty():
            return
        total = sweep_size(list(config.hydra.overrides.task))
        stop = threading.Event()
        thread = threading.Thread(
            target=_watch, args=(Path(config.hydra.sweep.dir), total, stop), daemon=True
        )
        _watcher.update(thread=thread, stop=stop)
        thread.start()

    def on_multirun_end(self, config, **kwargs) -> None:
        if _watcher:
            _watcher.pop("stop").set()
            _watcher.pop("thread").join()
