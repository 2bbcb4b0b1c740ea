"""The claims report's comparison rows: one family of paired comparisons per experiment and claim
set, as docs/preregistration/claims.yaml fixes it (`families`), read from the sweeps' records
(pgn.experiments.run_data).

A family's `measure` says what is paired on each instance (the instance, its start and every
random number shared):
    log_ratio        log(U_A / U_B) of the final objective (higher is better), |d| <= tie a tie
    difference       U_A - U_B of the final objective (higher is better)
    time_to_target   iterations to 99% of the instance's best U, censored at the budget (lower is
                     better; pgn.experiments.time_to_target)
The test is the sign test on the untied outcomes, Holm across the family's pairs, and the verdict
pgn.experiments.paired.verdict (with "not testable at this n"). The estimate is the median paired
difference with the order-statistic interval, except for time to target, whose differences are
censored: there the estimate is the paired win probability wins / (wins + losses) (what the sign
test tests against 1/2) with its Clopper-Pearson interval, and `arm_details` reports the rest.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from pgn.experiments import nonlinear as report_nonlinear
from pgn.experiments import time_to_target as ttt
from pgn.experiments.paired import family as paired_family

NAMES = {
    "approximate_newton": "approximate Newton",
    "diagonal_newton": "diagonal approximate Newton",
    "gauss_newton": "Gauss-Newton 1 (H1' + H2)",
    "steepest": "steepest ascent",
    "natural": "natural gradient",
    "em": "EM",
    "newton": "Newton",
    "diagonal_gauss_newton": "diagonal Gauss-Newton 1",
}
MEASURES = {
    "log_ratio": "median log(U_A / U_B) of the final objective",
    "difference": "median U_A - U_B of the final objective",
    "time_to_target": "censored iterations to 99% of the instance's best U: paired win probability",
}


@dataclass(frozen=True)
class Row:
    claim: str
    experiment: str
    statistic: str
    estimate: str
    interval: str
    n: str
    verdict: str
    figure: str = ""


def fmt(x: float | None) -> str:
    """A finite number to 3 significant figures; None as 'not reached'."""
    if x is None:
        return "not reached"
    if not math.isfinite(x):
        raise ValueError(f"claims: a non-finite estimate {x} would be printed")
    return f"{x:.3g}"


def values(records: list[dict], spec: dict) -> dict[str, dict[int, float]]:
    """{optimiser: {repetition: the measured value}} of a family's records: log objective for
    log_ratio, objective for difference, iterations to target (inf: never) for time_to_target."""
    if spec["measure"] == "difference" and records and "tuning" in records[0]:
        # a tuned sweep's records (the nonlinear system's) hold every scale of every optimiser:
        # each is compared at the scale its tuning rows chose, on the other rows
        chosen = report_nonlinear.chosen(records)
        records = [r for group in chosen.values() for r in group]
    out = defaultdict(dict)
    for r in records:
        if spec.get("estimator", r.get("estimator")) != r.get("estimator"):
            continue
        if spec.get("noise", r.get("noise")) != r.get("noise"):
            continue
        if spec["measure"] == "time_to_target":
            reached = r["reach_iteration"]
            out[r["optimiser"]][r["repetition"]] = math.inf if reached is None else reached
        elif spec["measure"] == "log_ratio":
            out[r["optimiser"]][r["repetition"]] = math.log(r["objective"])
        else:
            out[r["optimiser"]][r["repetition"]] = r["objective"]
    return out


def family_rows(name: str, spec: dict, records: list[dict], figure: str, label: str) -> list[Row]:
    """The rows of one family: each of spec["pairs"] that both optimisers ran, Holm within it."""
    measured = values(records, spec)
    found = []
    for a, b in spec["pairs"]:
        shared = sorted(set(measured.get(a, {})) & set(measured.get(b, {})))
        if shared:
            va = np.array([measured[a][i] for i in shared], dtype=float)
            vb = np.array([measured[b][i] for i in shared], dtype=float)
            found.append(((a, b), va, vb))
    lower = spec["measure"] == "time_to_target"
    rows = []
    for c in paired_family(found, higher=not lower, resolution=spec["tie"]):
        (a, b), test = c.name, c.sign
        if lower:
            win = ttt.paired_win(test.wins, test.losses)
            estimate = "no untied pair" if win is None else fmt(win.value)
            interval = "" if win is None else f"[{fmt(win.low)}, {fmt(win.high)}]"
        else:
            estimate = fmt(c.interval.median)
            interval = (
                "n < 6"
                if math.isnan(c.interval.coverage)
                else f"[{fmt(c.interval.low)}, {fmt(c.interval.high)}]"
            )
        rows.append(
            Row(
                f"{NAMES.get(a, a)} beats {NAMES.get(b, b)}",
                f"{label} (family {name})",
                f"{MEASURES[spec['measure']]}; sign test {test.wins}/{test.losses}/{test.ties} "
                f"(won/lost/tied), p {test.p:.3g}, Holm {c.holm_p:.3g}",
                estimate,
                interval,
                str(len(c.differences)),
                c.verdict,
                figure,
            )
        )
    return rows


def arm_details(spec: dict, records: list[dict]) -> list[list[str]]:
    """The secondary statistics of a time-to-target family, one row per pair: each method's share
    reaching the target (Clopper-Pearson), McNemar's exact p on the pairs where one reached it,
    each method's Kaplan-Meier median iterations (and seconds) with their intervals, and the
    geometric-mean ratio of 1 + iterations on the pairs where both reached it."""
    by = defaultdict(dict)
    for r in records:
        if r["noise"] == spec["noise"]:
            by[r["optimiser"]][r["repetition"]] = r
    out = []
    for a, b in spec["pairs"]:
        shared = sorted(set(by.get(a, {})) & set(by.get(b, {})))
        if not shared:
            continue
        ra, rb = [by[a][i] for i in shared], [by[b][i] for i in shared]
        hit_a = np.array([r["reach_iteration"] is not None for r in ra])
        hit_b = np.array([r["reach_iteration"] is not None for r in rb])
        both = hit_a & hit_b
        only_a, only_b = int((hit_a & ~hit_b).sum()), int((hit_b & ~hit_a).sum())
        ratio = ttt.geometric_ratio(
            [r["reach_iteration"] for r, h in zip(ra, both, strict=True) if h],
            [r["reach_iteration"] for r, h in zip(rb, both, strict=True) if h],
        )
        seconds = [_median(group, "reach_seconds", "seconds") for group in (ra, rb)]
        out.append(
            [
                f"{NAMES.get(a, a)} vs {NAMES.get(b, b)}",
                _share(hit_a),
                _share(hit_b),
                f"{only_a}/{only_b}, p {ttt.mcnemar(only_a, only_b):.3g}",
                _median(ra, "reach_iteration", "budget"),
                _median(rb, "reach_iteration", "budget"),
                "both reached < 2" if ratio is None else _estimate(ratio) + f" ({both.sum()})",
                "; ".join(seconds),
            ]
        )
    return out


def _share(hits: np.ndarray) -> str:
    e = ttt.clopper_pearson(int(hits.sum()), len(hits))
    return f"{int(hits.sum())}/{len(hits)} [{fmt(e.low)}, {fmt(e.high)}]"


def _estimate(e: ttt.Estimate) -> str:
    return f"{fmt(e.value)} [{fmt(e.low)}, {fmt(e.high)}]"


def _median(records: list[dict], key: str, budget: str) -> str:
    """The Kaplan-Meier median of `key` (None: never). A run that never reached the target never
    will (it ran its budget, or stopped where it could not move), so it is censored past every
    run's end, at the largest `budget` of the records, not at its own (a run that stopped early
    censored at its stop would leave the runs still at risk to decide the median)."""
    horizon = max(r[budget] for r in records)
    times = [horizon if r[key] is None else r[key] for r in records]
    m = ttt.kaplan_meier_median(times, [r[key] is not None for r in records])
    bound = f"> {fmt(horizon)}"
    show = lambda x: bound if x is None else fmt(x)  # noqa: E731
    return f"{show(m.value)} [{show(m.low)}, {show(m.high)}]"
