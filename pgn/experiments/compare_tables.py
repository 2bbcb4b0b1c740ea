"""The tables of a comparison's report (pgn.experiments.compare): per environment each method's
final return, steps and seconds, and a reference method paired with each other one on seeds
(pgn.experiments.paired: sign test and Wilcoxon on the differences of final return, Holm across
the methods of an environment or across every pair; the verdict rule is paired's). Rows are
compare.run_one's: {env, method, seed, steps, seconds, return, stderr[, diagnostics, late]}.
"""

from __future__ import annotations

import numpy as np

from pgn.core.standard_error import mean_and_stderr, plus_minus
from pgn.experiments.learning_at_budget import late_table
from pgn.experiments.paired import family, paired_t
from pgn.experiments.run_diagnostics import diagnostics_table


def _pairs(by: dict, methods: list[str], reference: str) -> list[tuple]:
    """(method, the reference's returns, the method's) on the seeds both ran, for each method."""
    pairs = []
    for method in methods:
        if method == reference or reference not in by:
            continue
        shared = sorted(set(by[reference]) & set(by[method]))
        if shared:
            ours = np.array([by[reference][s]["return"] for s in shared])
            pairs.append((method, ours, np.array([by[method][s]["return"] for s in shared])))
    return pairs


def _comparison_row(env_id: str, reference: str, c) -> str:
    """One paired comparison (pgn.experiments.paired.Comparison) as a row of the report."""
    d, interval = c.differences, c.interval
    t = paired_t(d) if len(d) > 1 else None
    mean = f"{t.mean:+.1f} [{t.low:+.1f}, {t.high:+.1f}] | {t.p:.3g}" if t else "- | -"
    finite = np.isfinite([interval.low, interval.high]).all()
    span = f"[{interval.low:+.1f}, {interval.high:+.1f}]" if finite else "[n < 6]"
    return (
        f"| {env_id} | {reference} - {c.name} | {len(d)} "
        f"| {interval.median:+.1f} {span} "
        f"| {mean} | {c.sign.wins}-{c.sign.losses} | {c.sign.p:.3g} | {c.wilcoxon_p:.3g} "
        f"| {c.holm_p:.3g} | {c.verdict} |"
    )


FAMILIES = {"methods": "across the methods of an environment",
            "environments": "across every environment's pairs (one family)"}  # fmt: skip


def _by_method(results: list[dict], env_id: str, reference: str) -> dict:
    """{method: {seed: row}} of env_id's rows, the reference first, then by name."""
    rows = [r for r in results if r["env"] == env_id]
    methods = sorted({r["method"] for r in rows}, key=lambda m: (m != reference, m))
    return {m: {r["seed"]: r for r in rows if r["method"] == m} for m in methods}


def comparisons(results: list[dict], reference: str, holm: str = "methods") -> list[tuple]:
    """(environment, pgn.experiments.paired.Comparison) of `reference` against each other
    method, paired on seeds, Holm across the methods of an environment (holm="methods") or
    across every environment's pairs (holm="environments")."""
    pairs = []
    for env_id in sorted({r["env"] for r in results}):
        by = _by_method(results, env_id, reference)
        pairs.append([(env_id, *pair) for pair in _pairs(by, list(by), reference)])
    families = [[p for group in pairs for p in group]] if holm == "environments" else pairs
    found = []
    for group in families:
        tests = family([(name, a, b) for _, name, a, b in group])
        found += [(env_id, c) for (env_id, *_), c in zip(group, tests, strict=True)]
    return found


def report(results: list[dict], budget: int, reference: str, holm: str = "methods") -> str:
    """Per environment: each method's final return (mean ± s.e. over seeds, its range), steps
    and seconds per 100k steps; and `reference` against each other method (comparisons())."""
    lines = [
        f"Budget {budget:,} environment steps a run; final return = mean undiscounted return of "
        "fresh episodes of the stochastic policy, shared resets; seconds = training wall time "
        "per 100,000 environment steps, one run a core.",
        "",
        "| environment | method | seeds | final return (mean ± s.e.) | min .. max "
        "| steps used (mean) | s / 100k steps |",
        "|---|---|---|---|---|---|---|",
    ]
    for env_id in sorted({r["env"] for r in results}):
        by = _by_method(results, env_id, reference)
        for method, runs in by.items():
            values = [r["return"] for r in runs.values()]
            mean, spread = mean_and_stderr(values)
            steps = np.mean([r["steps"] for r in runs.values()])
            lines.append(
                f"| {env_id} | {method} | {len(values)} | {plus_minus(mean, spread)} "
                f"| {min(values):.1f} .. {max(values):.1f} | {steps:,.0f} "
                f"| {seconds_per_100k(runs.values()):,.0f} |"
            )
    rows = [_comparison_row(env_id, reference, c)
            for env_id, c in comparisons(results, reference, holm)]  # fmt: skip
    lines += diagnostics_table(results) + late_table(results)
    if rows:
        lines += [
            "",
            "Paired on seeds: the median difference of final return with its distribution-free "
            "95% interval (none below 6 seeds), the mean difference with its t interval and "
            "paired t p (a reading, not the verdict), wins-losses, the sign test, Wilcoxon, Holm "
            f"{FAMILIES[holm]}; "
            f"verdict on '{reference} returns more' "
            "(pgn.experiments.paired's rule, on the Holm-adjusted sign test: it cannot reject "
            "below 6 seeds, nor below 8 across 6 methods).",
            "",
            "| environment | paired difference | seeds | median [95% interval] "
            "| mean [95% t interval] | t p | wins-losses | sign test p | Wilcoxon p "
            "| Holm p (sign) | verdict |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
            *rows,
        ]
    return "\n".join(lines) + "\n"


def seconds_per_100k(rows) -> float:
    """The mean over runs of training seconds per 100,000 environment steps."""
    return float(np.mean([1e5 * r["seconds"] / r["steps"] for r in rows]))
