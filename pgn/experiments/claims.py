"""The claims report: each claim of Furmston & Barber (2012) and its journal version, the test that
docs/preregistration/claims.yaml fixed for it before its runs, its estimate, a 95% interval, the
number of paired instances and a verdict; then the exact checks, the natural-step claim and the
findings, each counted apart.

    python -m pgn.experiments.claims --extract SWEEPS_DIR DATA_DIR   (the sweeps' records)
    python -m pgn.experiments.claims DATA_DIR OUT.md                 (the report, from them alone)

`make reproduce` does both: the records (pgn.experiments.run_data; one small CSV per sweep) are
committed under docs/results/data/, and the report regenerates from them byte for byte without
the runs. The comparisons' families, pairs, statistics and rule are the plan's
(pgn.experiments.claim_rows); a report whose records were not made on the plan's seeds.master
at its scale says so and calls its verdicts exploratory. The Tetris claim's primary test is its
own pre-registered confirmation (docs/preregistration/tetris_confirmation.yaml), read from its
committed scores.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import yaml

from pgn.experiments import arm as report_arm
from pgn.experiments import claim_checks as checks
from pgn.experiments import nonlinear as report_nonlinear
from pgn.experiments import run_data, tetris_confirm
from pgn.experiments import tabular as report_tabular
from pgn.experiments import tetris as report_tetris
from pgn.experiments.claim_rows import NAMES, Row, arm_details, family_rows
from pgn.experiments.paired import NOT_TESTABLE
from pgn.experiments.runs import markdown_row

ROOT = Path(__file__).resolve().parents[2]
PLAN = ROOT / "docs/preregistration/claims.yaml"
CONFIRM = ROOT / "docs/results/data/tetris_confirm.csv"


def _size(path: Path) -> int:
    return int(path.stem.split("_S")[1]) if "_S" in path.stem else 0


def extract(sweeps: Path, data: Path) -> list[Path]:
    """Each sweep's records under `data`, one CSV per sweep found under `sweeps` (make reproduce's
    layout: tabular or tabular_S<S>, tetris, arm_tuning, arm, nonlinear), from which every
    report's tables regenerate (the figures need the runs)."""
    arm = lambda p: report_arm.records(report_arm.arm_runs(p))  # noqa: E731
    readers = {
        "tabular": lambda p: report_tabular.records(report_tabular.finished(p)),
        "tetris": lambda p: report_tetris.records(report_tetris.load(p)),
        "arm": arm,
        "arm_tuning": arm,
        "nonlinear": lambda p: report_nonlinear.records(report_nonlinear.finished(p)),
    }
    written = []
    for path in sorted(p for p in sweeps.iterdir() if p.is_dir()):
        kind = path.name.split("_S")[0]
        if kind in readers and (records := readers[kind](path)):
            run_data.write(data / f"{path.name}.csv", records)
            written.append(data / f"{path.name}.csv")
    return written


def comparisons(data: Path, plan: dict) -> tuple[list[Row], dict, set]:
    """(rows, {family: its time-to-target details}, the seeds.master values the records hold)."""
    rows, details, masters = [], {}, set()
    for name, spec in plan["families"].items():
        for path in sorted(data.glob(f"{spec['sweep']}*.csv"), key=_size):
            if path.stem.split("_S")[0] != spec["sweep"]:
                continue
            records = run_data.read(path)
            masters |= {r["master"] for r in records}
            size = f", S = {_size(path)}" if _size(path) else ""
            rows += family_rows(name, spec, records, f"{path.stem}.png", f"{path.stem}{size}")
            if spec["measure"] == "time_to_target":
                details[f"{name}{size}"] = arm_details(spec, records)
    return rows, details, masters


def confirmation_row(scores: Path) -> list[Row]:
    """The Tetris claim's pre-registered primary test, from its committed per-run scores."""
    if not scores.exists():
        return []
    plan = tetris_confirm.load_plan(tetris_confirm.PLAN)
    primary = plan["primary"]
    values = tetris_confirm.load_scores(scores)
    entry = tetris_confirm.test_pair(
        values, primary["reference"], primary["other"], primary["mark"], primary["alpha"]
    )
    t, sign = entry["t"], entry["sign"]
    complete = entry["n"] >= plan["repetitions"]
    return [
        Row(
            f"{NAMES[primary['reference']]} beats {NAMES[primary['other']]}",
            f"Tetris (tetris_confirm, seeds.master {plan['master']}), iteration {primary['mark']}",
            f"ratio of 1 + lines per game, exp(mean paired log difference); paired t p {t.p:.3g}; "
            f"sign test {sign.wins}/{sign.losses}",
            f"{math.exp(t.mean):.3g}",
            f"[{math.exp(t.low):.3g}, {math.exp(t.high):.3g}]",
            str(entry["n"]),
            entry["verdict"] if complete else f"none yet ({entry['n']} of {plan['repetitions']})",
            "tetris_confirm.png",
        )
    ]


def table(rows: list[Row]) -> str:
    head = "| claim | experiment | statistic | estimate | 95% interval | n | verdict | figure |\n"
    head += "|---|---|---|---|---|---|---|---|\n"
    body = "".join(
        markdown_row([r.claim, r.experiment, r.statistic, r.estimate, r.interval, r.n,
                      f"**{r.verdict}**", f"[{r.figure}]({r.figure})" if r.figure else ""])
        for r in rows
    )  # fmt: skip
    return head + body


def details_table(details: dict) -> str:
    head = (
        "| family | pair (A vs B) | A reached 99% [95%] | B reached 99% [95%] | only A / only B, "
        "McNemar p | A: KM median iterations [95%] | B: KM median iterations [95%] | "
        "(1 + iterations) ratio A / B, both reached [95%] (pairs) | KM median seconds A; B |\n"
    )
    head += "|---|---|---|---|---|---|---|---|---|\n"
    return head + "".join(
        markdown_row([name, *cells]) for name, rows in details.items() for cells in rows
    )


VERDICTS = (
    "supported",
    "not supported",
    "inconclusive",
    NOT_TESTABLE,
    "holds",
    "fails",
    "reported",
)


def counts_table(kinds: dict[str, list[Row]]) -> str:
    """One row per kind of row, counting its verdicts (each kind is counted apart)."""
    for rows in kinds.values():
        unknown = {r.verdict for r in rows} - set(VERDICTS)
        if unknown and not all(v.startswith("none yet") for v in unknown):
            raise ValueError(f"claims: verdicts {sorted(unknown)} are not among {VERDICTS}")
    head = "| rows | " + " | ".join(VERDICTS) + " |\n|---|" + "---|" * len(VERDICTS) + "\n"
    return head + "".join(
        markdown_row([kind, *(sum(r.verdict == v for r in rows) for v in VERDICTS)])
        for kind, rows in kinds.items()
    )


def _status(plan: dict, scale: str, masters: set, registered: bool) -> str:
    if registered:
        return (
            f"pre-registered: these records are the plan's runs ({scale} scale, seeds.master "
            f"{plan['master']})"
        )
    return (
        f"exploratory: these records are on seeds.master {sorted(masters)} at the {scale} "
        f"scale, and the plan fixes seeds.master {plan['master']} at the {plan['scale']} scale"
    )


def report(data: Path, out: Path, plan_path: Path = PLAN, confirm: Path = CONFIRM) -> str:
    """claims.md from the records under `data` (extract), the Tetris confirmation's scores and the
    exact checks; written to `out` and returned."""
    plan = yaml.safe_load(plan_path.read_text())
    rows, details, masters = comparisons(data, plan)
    scale = data.name
    registered = masters == {plan["master"]} and scale == plan["scale"]
    status = _status(plan, scale, masters, registered)
    confirmation = confirmation_row(confirm)
    exact = checks.h2_semidefinite() + checks.affine_invariance()
    exact += checks.em_equals_newton_step() + checks.decomposition()
    step, _ = checks.natural_step_arm(plan["natural_step"])
    findings = [r for r in exact if r.verdict == "reported"] + checks.natural_step_gibbs()
    exact = [r for r in exact if r.verdict != "reported"]
    families = ", ".join(f"{n} ({len(s['pairs'])} pairs)" for n, s in plan["families"].items())
    text = (
        "# Claims\n\n"
        f"Generated by `python -m pgn.experiments.claims` from the records in `data/{scale}/`"
        f" under `docs/preregistration/claims.yaml`: {status}. How each row is tested: the "
        "docstrings of `pgn/experiments/claim_rows.py` and `claim_checks.py`.\n\n"
        "Counts, each kind of row apart (the comparisons at this scale only):\n\n"
        + counts_table(
            {
                f"comparisons ({'pre-registered' if registered else 'exploratory'})": rows,
                "the natural-step claim": step,
                "Tetris: the pre-registered confirmation": confirmation,
                "exact checks": exact,
                "findings (no verdict)": findings,
            }
        )
        + "\n"
        "## Comparisons\n\n"
        f"One Holm family per experiment and claim set: {families}. A pair with 5 or fewer untied "
        f"outcomes is {NOT_TESTABLE} (its smallest sign-test p exceeds 0.05).\n\n"
        + table(rows)
        + "\n## Time to target on the arm: the secondary statistics\n\n"
        "A run that never reaches 99% of its instance's best U is censored at its budget (KM: "
        "Kaplan-Meier, with the Brookmeyer-Crowley interval; `> T`: not reached within the "
        "budget T). Seconds are each lane's share of a batch on a shared machine: reported, never "
        "tested.\n\n"
        + details_table(details)
        + "\n## The natural-step claim\n\n"
        + table(step)
        + "\n## Tetris: the pre-registered confirmation\n\n"
        "The exploratory 24 repetitions of `tetris_claim` (`tetris_claim.md`) and the fixed-policy "
        "study (`tetris_directions.md`) are secondary; their runs are not committed.\n\n"
        + table(confirmation)
        + "\n## Exact checks\n\n"
        + table(exact)
        + "\n## Findings\n\n"
        + table(findings)
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("source", type=Path, help="DATA_DIR, or SWEEPS_DIR with --extract")
    parser.add_argument("out", type=Path, help="OUT.md, or DATA_DIR with --extract")
    parser.add_argument("--extract", action="store_true", help="write the sweeps' records")
    parser.add_argument("--plan", type=Path, default=PLAN)
    options = parser.parse_args()
    if options.extract:
        for path in extract(options.source, options.out):
            print(f"pgn claims: wrote {path}")
    else:
        print(report(options.source, options.out, options.plan))


if __name__ == "__main__":
    main()
