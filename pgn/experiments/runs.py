"""What every experiment's report shares: loading a sweep's runs, and writing a report's figure and
Markdown table."""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

# the order in which reports list optimisers (rows, legends, colours)
OPTIMISERS = ("steepest", "natural", "em", "approximate_newton", "diagonal_newton", "newton",
              "gauss_newton", "diagonal_gauss_newton", "approximate_newton_cg",
              "natural_cg")  # fmt: skip


def load_runs(sweep: Path) -> list[dict]:
    """Every run under `sweep`: config, per-iteration curves, summary (None if unfinished)."""
    runs = []
    for path in sorted(sweep.rglob("history.jsonl")):
        config = OmegaConf.to_container(OmegaConf.load(path.parent / "config.yaml"))
        rows = [json.loads(line) for line in path.read_text().splitlines()]
        summary = path.parent / "summary.json"

        runs.append(
            {
                "path": str(path.parent),
                "config": config,
                "optimiser": config["optimiser"]["name"],
                "estimator": config["env"].get("estimator", config["env"]["name"]),
                "step": config["step"]["name"],
                "alpha": config["step"].get("alpha"),  # a schedule's or a fixed step's
                "repetition": config["seeds"]["repetition"],
                "iterations": config["iterations"],
                "summary": json.loads(summary.read_text()) if summary.exists() else None,
                "params": [r.get("params") for r in rows],
                "estimate": _curve(rows, "objective/estimate"),
                "exact": np.array([r["objective/exact"] for r in rows], dtype=float),
                "seconds": np.array([r.get("time/iteration", 0.0) for r in rows], dtype=float),
                # objective evaluations per row: the estimate and the step's trials
                "evaluations": np.array(
                    [(1 if r["iteration"] else 0) + r.get("step/evaluations", 0) for r in rows],
                    dtype=float,
                ),
                "samples": np.array([r["samples/total"] for r in rows], dtype=float),
                "safeguarded": sum(r.get("direction/safeguarded", 0.0) for r in rows),
                "complete": len(rows) == config["iterations"] + 1,
            }
        )
    return runs


def stopped(summary: dict) -> dict:
    """{"stopped": why a run stopped before its budget, "stopped_at": the iteration}, both None
    if it ran its budget."""
    early = summary.get("stopped")
    return {"stopped": early["reason"] if early else None,
            "stopped_at": early["iteration"] if early else None}  # fmt: skip


def markdown_row(cells) -> str:
    """One Markdown table row; a `|` inside a cell is escaped, so it cannot split the cell."""
    return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |\n"


def _curve(rows: list[dict], key: str) -> np.ndarray:
    return np.array([r.get(key, np.nan) for r in rows], dtype=float)


def publish(prefix: Path, title: str, draw, text: str) -> str:
    """Write PREFIX.png (by draw(path)) and PREFIX.md (title and text); returns the text."""
    prefix.parent.mkdir(parents=True, exist_ok=True)
    draw(prefix.with_suffix(".png"))
    prefix.with_suffix(".md").write_text(f"# {title}\n\n{text}")
    return text


def copy_out(paths: list[Path], destination: Path | None) -> None:
    """Copy a report's files (its Markdown, its figure) into `destination` (an experiment's
    --publish, e.g. docs/results), if one is given."""
    if destination is None:
        return
    destination.mkdir(parents=True, exist_ok=True)
    for path in paths:
        shutil.copy(path, destination / path.name)


def command_line(report_function, doc: str, title: str) -> None:
    """`python -m pgn.experiments.<name> SWEEP_DIR OUT_PREFIX [--title T]`."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("sweep", type=Path)
    parser.add_argument("prefix", type=Path)
    parser.add_argument("--title", default=title)
    args = parser.parse_args()
    print(report_function(args.sweep, args.prefix, args.title))


def save(fig, path: Path, title: str | None = None, dpi: int = 120) -> None:
    """A report figure's last steps: the title, a tight layout, the file, and the figure closed."""
    import matplotlib.pyplot as plt

    if title is not None:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
