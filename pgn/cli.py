"""The `pgn` command: a Hydra app around pgn.train.

pgn                                          one run with conf/config.yaml's defaults
pgn optimiser=natural step=line_search       choose config-group options
pgn -m optimiser=steepest,natural seeds.repetition=0,1 hydra/launcher=joblib
pgn hydra.run.dir=runs/x resume=true         continue a killed run
pgn resume runs/x [iterations=400]           the same, with the run's own saved config
pgn evaluate runs/x [--episodes N]           the run's final policy on fresh seeds
pgn export runs/sweep --csv out.csv          every history under a directory, one table
"""

from __future__ import annotations

import sys
from importlib import metadata
from pathlib import Path

import hydra
from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from pgn import runs
from pgn.config import Config, RunError
from pgn.train import train

CONFIG_DIR = str(Path(__file__).resolve().parent / "conf")  # conf/, linked or shipped beside
ConfigStore.instance().store(name="base_config", node=Config)


_entered = []  # set once Hydra has composed a config and handed it over


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="config")
def _app(cfg: DictConfig) -> float | None:
    _entered.append(True)
    multirun = HydraConfig.get().mode == RunMode.MULTIRUN
    sweep_bar = multirun and cfg.progress  # the sweep's one bar (pgn.sweep_progress) stands for
    cfg.progress = cfg.progress and not multirun  # its jobs' bars, which would interleave
    code, summary = _run(cfg, Path(HydraConfig.get().runtime.output_dir), sweep_bar)
    if code:
        raise SystemExit(code)
    summaries = summary if isinstance(summary, list) else [summary]
    return sum(s["objective"] for s in summaries) / len(summaries)


def _run(cfg: DictConfig, run_dir: Path, sweep_bar: bool = False):
    """Train, and say how it ended in one line per lane: (exit code, summary, a list of them for
    lanes, or None). Under a sweep's bar on a terminal, the line first clears the bar's line (the
    bar redraws below it)."""
    try:
        summary = train(cfg, run_dir)
    except RunError as error:
        print(f"pgn: {error}", file=sys.stderr)
        return 2, None
    except KeyboardInterrupt:
        print(f"pgn: interrupted; continue with: pgn resume {run_dir}", file=sys.stderr)
        return 130, None
    clear = "\r\x1b[K" if sweep_bar and sys.stdout.isatty() else ""
    if isinstance(summary, list):
        first = cfg.seeds.repetition
        lines = [
            closing_line(run_dir / f"seeds.repetition={first + i}", s)
            for i, s in enumerate(summary)
        ]
    else:
        lines = [closing_line(run_dir, summary)]
    print(clear + "\n".join(lines))
    return 0, summary


def closing_line(run_dir: Path, summary: dict) -> str:
    stopped = summary.get("stopped")
    why = f", stopped early: {stopped['reason']}" if stopped else ""
    return (
        f"pgn: {run_dir}: objective {summary['objective']:.6g} after {summary['iterations']} "
        f"iterations, {summary['seconds']:.1f} s{why}"
    )


def resume(args: list[str]) -> int:
    """`pgn resume RUN_DIR [key=value ...]`: continue the run in RUN_DIR with the config it saved
    (config.yaml), changed by the key=value pairs (those that change no number, or a larger
    `iterations`). Returns the exit code."""
    if not args or args[0].startswith("-"):
        print("usage: pgn resume RUN_DIR [key=value ...]", file=sys.stderr)
        return 2
    run_dir = Path(args[0])
    saved = run_dir / "config.yaml"
    if not saved.exists():
        print(
            f"pgn: resume: {run_dir} holds no config.yaml: not a pgn run directory", file=sys.stderr
        )
        return 2
    cfg = OmegaConf.merge(OmegaConf.load(saved), OmegaConf.from_dotlist(args[1:]))
    cfg.resume = True
    return _run(cfg, run_dir)[0]


def _writable_output(args: list[str]) -> str | None:
    """The error for an output directory named on the command line that cannot be created."""
    for arg in args:
        key, _, value = arg.partition("=")
        if key in ("hydra.run.dir", "hydra.sweep.dir") and value and "${" not in value:
            try:
                Path(value).mkdir(parents=True, exist_ok=True)
            except OSError as error:
                return f"pgn: {key}={value}: the run directory cannot be created ({error.strerror})"
    return None


def main() -> None:
    if sys.argv[1:2] == ["--version"]:  # pgn's, not Hydra's
        print(f"pgn {metadata.version('pgn')}")
        return
    if sys.argv[1:2] in (["evaluate"], ["export"]):
        raise SystemExit(runs.main(sys.argv[1], sys.argv[2:]))
    if sys.argv[1:2] == ["resume"]:
        raise SystemExit(resume(sys.argv[2:]))
    if (problem := _writable_output(sys.argv[1:])) is not None:
        print(problem, file=sys.stderr)
        raise SystemExit(2)
    multirun = any(a in ("-m", "--multirun") for a in sys.argv[1:])
    try:
        _app()
    except SystemExit as done:
        # Hydra printed why it refused the config (type, unknown key, missing option; the full
        # key named) and exits 1: a config error exits 2, as pgn's own checks do
        if done.code == 1 and not _entered and not multirun:
            raise SystemExit(2) from None
        raise
