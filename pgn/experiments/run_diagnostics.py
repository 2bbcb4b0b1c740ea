"""How a comparison's pgn runs took their steps (pgn.experiments.compare): per run, from its
history.jsonl, the share of zero steps, the trust region's backtracks, the share of directions
whose CG met negative curvature and the cosine between direction and gradient; their table."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def diagnostics(run_dir: Path) -> dict[str, float]:
    """How a pgn run's steps went, over its iterations: the share whose trust-region step found
    no improvement (a zero step), the mean backtracks, the share whose CG met negative
    curvature, and the mean cosine between the direction and the gradient (1: steepest ascent),
    slope / (|p| |grad U|). Keys absent from the run's rows are left out."""
    rows = [json.loads(line) for line in (run_dir / "history.jsonl").read_text().splitlines()]
    rows = rows[1:]
    out = {"zero_steps": float(np.mean([r.get("step/size", 0.0) == 0 for r in rows]))}
    for key, name in (("step/backtracks", "backtracks"),
                      ("direction/negative_curvature", "negative_curvature")):  # fmt: skip
        values = [r[key] for r in rows if r.get(key) is not None]
        if values:
            out[name] = float(np.mean(values))
    cosines = [r["direction/slope"] / (r["direction/norm"] * r["gradient/norm"]) for r in rows
               if r.get("direction/norm") and r.get("gradient/norm")]  # fmt: skip
    if cosines:
        out["cosine_to_gradient"] = float(np.mean(cosines))
    return out


def diagnostics_table(results: list[dict]) -> list[str]:
    """The pgn runs' step diagnostics (diagnostics()), means over seeds, where rows hold them."""
    keys = ("zero_steps", "backtracks", "negative_curvature", "cosine_to_gradient")
    groups = {}
    for r in results:
        if "diagnostics" in r:
            groups.setdefault((r["env"], r["method"]), []).append(r["diagnostics"])
    if not groups:
        return []
    lines = ["", "How pgn's steps went (means over seeds of each run's mean over iterations): the "
             "share of zero steps, trust-region backtracks, the share of directions whose CG met "
             "negative curvature, and the cosine between direction and gradient.", "",
             "| environment | method | zero steps | backtracks | negative curvature "
             "| cosine to the gradient |", "|---|---|---|---|---|---|"]  # fmt: skip
    for (env_id, method), found in sorted(groups.items()):
        cells = []
        for key in keys:
            values = [d[key] for d in found if key in d]
            cells.append(f"{np.mean(values):.3f}" if values else "-")
        lines.append(f"| {env_id} | {method} | {' | '.join(cells)} |")
    return lines
