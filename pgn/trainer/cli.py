"""The `pgn` command: a Hydra app around pgn.trainer.loop.

pgn                                          one run with conf/config.yaml's defaults
pgn optimiser=natural step=line_search       choose config-group options
pgn -m optimiser=steepest,natural seeds.repetition=0,1 hydra/launcher=joblib
pgn hydra.run.dir=runs/x resume=true         continue a killed run
pgn resume runs/x [iterations=400]           the same, with the run's own saved config
pgn evaluate runs/x [--episodes N]           the run's final policy on fresh seeds
pgn export runs/sweep --csv out.csv          every history under a directory, one table
pgn compare runs/a runs/b                    are two runs the same, timings aside?
pgn --cfg job                                every config key with its value
"""

from __future__ import annotations

import os
import signal
import sys
from importlib import metadata
from pathlib import Path

import hydra
from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from pgn.tasks.registry import ENVIRONMENTS
from pgn.trainer import saved as saved_runs
from pgn.trainer.config import (
    REGISTRIES,
    Config,
    ConfigError,
    RunError,
    check_overrides,
    store_schemas,
    unnamed_keys,
)
from pgn.trainer.loop import train

CONFIG_DIR = str(Path(__file__).resolve().parents[1] / "conf")  # pgn/conf: linked, or shipped
ConfigStore.instance().store(name="base_config", node=Config)
store_schemas()
# default run directories end in the process id, so two runs started in one second differ
OmegaConf.register_new_resolver("pgn.pid", os.getpid, use_cache=True, replace=True)
OmegaConf.register_new_resolver("pgn.unnamed_keys", unnamed_keys, replace=True)


def compose(*overrides: str) -> DictConfig:
    """The config `pgn OVERRIDES` runs, composed in-process (Hydra's compose API): for
    pgn.train(compose("optimiser=natural"), "runs/mine")."""
    from hydra import compose as compose_config
    from hydra import initialize_config_dir

    store_schemas()  # components registered since import
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose_config("config", overrides=list(overrides))


_entered = []  # set once Hydra has composed a config and handed it over


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="config")
def _app(cfg: DictConfig) -> float | None:
    _entered.append(True)
    try:
        check_overrides(cfg, list(HydraConfig.get().overrides.task))
    except ConfigError as error:
        print(f"pgn: {error}", file=sys.stderr)
        raise SystemExit(2) from None
    multirun = HydraConfig.get().mode == RunMode.MULTIRUN
    # the sweep's one bar (pgn.trainer.sweep_progress) stands for its jobs' bars, which would
    # interleave
    sweep_bar = multirun and cfg.progress
    cfg.progress = cfg.progress and not multirun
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
    except KeyboardInterrupt as stop:
        if any(run_dir.rglob("checkpoint.pt")):  # the run's, or its lanes'
            print(f"pgn: interrupted; continue with: pgn resume {run_dir}", file=sys.stderr)
        else:
            print("pgn: interrupted before the first iteration was saved", file=sys.stderr)
        return 128 + getattr(stop, "signum", signal.SIGINT), None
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


RESUME_USAGE = "usage: pgn resume RUN_DIR [key=value ...]"
RESUME_HELP = (
    "Continue the run in RUN_DIR with the config it saved (config.yaml), changed by the\n"
    "key=value pairs: keys that change no number (threads, tensorboard, checkpoint_every, ...)\n"
    "or a larger iterations. Refused, with the keys named, if a change would alter its numbers."
)


def resume(args: list[str]) -> int:
    """`pgn resume RUN_DIR [key=value ...]` (RESUME_HELP); returns the exit code."""
    if args[:1] in (["-h"], ["--help"]):
        print(f"{RESUME_USAGE}\n\n{RESUME_HELP}")
        return 0
    if not args or args[0].startswith("-"):
        print(RESUME_USAGE, file=sys.stderr)
        return 2
    run_dir = Path(args[0])
    try:
        saved = saved_runs.saved_config(run_dir)
        changes = _typed_changes(saved, args[1:])
    except RunError as error:
        print(f"pgn: resume: {error}", file=sys.stderr)
        return 2
    cfg = OmegaConf.merge(saved, changes)
    cfg.resume = True
    return _run(cfg, run_dir)[0]


def _typed_changes(saved, pairs: list[str]):
    """The key=value pairs as a config, each checked against Config's types on the saved run."""
    bare = [p for p in pairs if "=" not in p]
    if bare:
        raise ConfigError(f"{bare[0]!r} is not key=value (e.g. iterations=400)")
    changes = OmegaConf.from_dotlist(pairs)
    try:
        OmegaConf.merge(OmegaConf.structured(Config), saved, changes)
    except OmegaConfBaseException as error:
        value = OmegaConf.select(changes, error.full_key) if error.full_key else None
        raise ConfigError(
            f"config: {error.full_key}={value!r} is invalid: {error.msg.splitlines()[0]}"
        ) from None
    check_overrides(saved, pairs)
    return changes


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


def _groups() -> dict[str, list[str]]:
    """The config groups and their options: the registered components', and conf/'s."""
    root = Path(CONFIG_DIR)
    groups = {group: set(registry) for group, registry in REGISTRIES.items()}
    groups.update(env=set(ENVIRONMENTS), policy={"mlp"}, seeds={"default"})
    for group in (path for path in root.iterdir() if path.is_dir()):
        options = {p.stem for p in group.glob("*.yaml")}  # conf/zoo's .yml are no group's
        if options:
            groups.setdefault(group.name, set()).update(options)
    return {group: sorted(options) for group, options in sorted(groups.items())}


def _unknown_option(args: list[str]) -> str | None:
    """The error for a config-group override naming no option of its group (optimiser=5)."""
    groups = _groups()
    for arg in args:
        group, sep, value = arg.partition("=")
        if not sep or group not in groups or "(" in value:
            continue
        for option in value.split(","):
            if option not in groups[group] and option != "null":
                return f"pgn: {group}={option}: no such option; {group} is one of {groups[group]}"
    return None


def _help() -> str:
    listed = "\n".join(f"  {g}: {', '.join(o)}" for g, o in _groups().items())
    return (
        f"{__doc__.strip()}\n\nconfig groups (the registered components, conf/'s presets):\n"
        f"{listed}\n\n`pgn resume --help`, "
        "`pgn evaluate --help`, `pgn export --help`, `pgn compare --help`; Hydra's own help: "
        "pgn --hydra-help"
    )


def main(args: list[str] | None = None) -> int:
    """The `pgn` command on `args` (sys.argv[1:] by default); returns the exit code."""
    args = sys.argv[1:] if args is None else args
    if args[:1] == ["--version"]:  # pgn's, not Hydra's
        print(f"pgn {metadata.version('pgn')}")
        return 0
    if args[:1] in (["-h"], ["--help"]):
        print(_help())
        return 0
    if args[:1] in (["evaluate"], ["export"], ["compare"]):
        return saved_runs.main(args[0], args[1:])
    if args[:1] == ["resume"]:
        return resume(args[1:])
    if (problem := _writable_output(args) or _unknown_option(args)) is not None:
        print(problem, file=sys.stderr)
        return 2
    multirun = any(a in ("-m", "--multirun") for a in args)
    sys.argv = [sys.argv[0], *args]  # Hydra reads its overrides there
    _entered.clear()
    try:
        _app()
    except SystemExit as done:
        # Hydra printed why it refused the config (type, unknown key, missing option; the full
        # key named) and exits 1: a config error exits 2, as pgn's own checks do
        if done.code == 1 and not _entered and not multirun:
            return 2
        return done.code if isinstance(done.code, int) else 1
    return 0
