"""A run directory's rules: who may write it, when a checkpoint may be resumed, and how
history.jsonl is kept whole.

A run directory holds provenance.json, config.yaml, checkpoint.pt (atomic), history.jsonl (one
line per iteration, appended after the checkpoint) and summary.json. One live process writes it
(a lock the kernel drops when the process dies); a resume is refused when the config would change
the checkpoint's numbers, and history.jsonl is cut back to, or completed from, the checkpoint.
"""

from __future__ import annotations

import fcntl
import json
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from pgn.steps import registry as step_rules
from pgn.trainer.config import Config, ConfigError, RunError, flat_keys, identity_rules


def identity(cfg: DictConfig) -> str:
    plain = OmegaConf.to_container(cfg, resolve=True)
    for key in Config.RUN_ONLY:
        plain.pop(key, None)
    return json.dumps(plain, sort_keys=True)


def check_resumable(saved: str, cfg: DictConfig, done: int, run_dir: Path) -> None:
    """Refuse to resume a checkpoint under a config that would change its numbers, naming every
    key that differs; harmless keys may differ, and `iterations` may grow past `done`. Checkpoints
    written when optimiser and step shared one dataclass record every component's keys: those
    outside the run's own component were never read, and are left out."""
    before, now = flat_keys(json.loads(saved)), flat_keys(json.loads(identity(cfg)))
    harmless, added = identity_rules(cfg)
    before = {k: v for k, v in before.items()
              if k in now or not k.startswith(("optimiser.", "step."))}  # fmt: skip
    before.update({k: v for k, v in added.items() if k not in before})
    keys = sorted(k for k in before.keys() | now.keys() if before.get(k) != now.get(k))
    extensible = step_rules.STEPS[cfg.step.name].extensible  # not a schedule of the run's length
    changed = [k for k in keys if k not in harmless and not (k == "iterations" and extensible)]
    if changed:
        shown = ", ".join(
            f"{k} (checkpoint {before.get(k)!r}, now {now.get(k)!r})" for k in changed
        )
        raise ConfigError(
            f"config: the checkpoint in {run_dir} was written with another configuration: "
            f"{shown}; resume with the checkpoint's values (`pgn resume {run_dir}` reads them), "
            "or choose another hydra.run.dir"
        )
    if cfg.iterations < done:
        raise ConfigError(
            f"config: iterations={cfg.iterations} is below the {done} the checkpoint in "
            f"{run_dir} has already run; resume with iterations >= {done}"
        )


def history_rows(path: Path) -> list[dict]:
    """Every row of a history.jsonl, or a RunError naming the line that is not one."""
    rows = []
    for number, line in enumerate(path.read_text().splitlines(), 1):
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            row = None
        if not isinstance(row, dict):
            raise RunError(f"line {number} of {path} is not a history row ({line[:40]!r})")
        rows.append(row)
    return rows


def checked_history(path: Path, iteration: int) -> list[dict]:
    """The rows 0 .. iteration - 1 at least that a checkpoint at `iteration` resumes after, read
    from history.jsonl; a last line cut short by a kill is dropped. Refuses, naming the file and
    the rows, a history that is missing, has a damaged line before its last, or lacks rows
    (they cannot be recomputed without running the whole run again)."""
    way_out = (
        "put back the file the run wrote, or start the run afresh in a new directory "
        "(hydra.run.dir=...); nothing was changed"
    )
    if not path.exists():
        raise RunError(
            f"history: {path} is missing, so its rows 0-{iteration - 1} are lost; {way_out}"
        )
    lines = path.read_text().splitlines()
    rows = []
    for number, line in enumerate(lines, 1):
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            if number == len(lines):  # torn by a kill while it was appended
                break
            raise RunError(
                f"history: line {number} of {path} is not JSON ({line[:40]!r}); {way_out}"
            ) from None
        if not isinstance(row, dict) or row.get("iteration") != len(rows):
            raise RunError(
                f"history: line {number} of {path} is not the row of iteration {len(rows)}; "
                f"{way_out}"
            )
        rows.append(row)
    if len(rows) < iteration:
        lost = f"row {iteration - 1} is" if len(rows) == iteration - 1 else (
            f"rows {len(rows)}-{iteration - 1} are")  # fmt: skip
        raise RunError(
            f"history: {path} ends at iteration {len(rows) - 1} but the checkpoint is at "
            f"{iteration}: {lost} lost; {way_out}"
        )
    return rows[: iteration + 1]


def restore_history(path: Path, state: dict) -> None:
    """Cut history.jsonl back to the checkpoint's iteration (a killed run may have appended a
    line, or half a line, after its checkpoint), or complete it with the checkpoint's last row
    (killed between the checkpoint and its line); refused as checked_history says. Rewritten
    atomically."""
    rows = checked_history(path, state["iteration"])
    if len(rows) == state["iteration"]:
        rows.append(state["last_row"])
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text("".join(json.dumps(r) + "\n" for r in rows))
    temporary.replace(path)


def hold(run_dir: Path):
    """An exclusive lock on run_dir/.lock for this process's lifetime (flock: the kernel drops
    it when the process dies, so a killed run leaves no stale lock)."""
    handle = open(run_dir / ".lock", "a")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        raise ConfigError(
            f"config: another live pgn run holds {run_dir} (its lock file {run_dir / '.lock'}); "
            "wait for it to finish, or choose another hydra.run.dir"
        ) from None
    return handle
