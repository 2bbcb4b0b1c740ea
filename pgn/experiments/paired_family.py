"""A pre-registered family of paired t tests on one environment (e.g.
docs/preregistration/hopper_full.yaml): the plan's reference against each method of `pairs`,
on the plan's seeds. For a pair, d_s = R_reference,s - R_other,s over the n seeds (final
returns, rows of pgn.experiments.compare.run_one), the mean difference with its 95% t interval,
the two-sided one-sample t p, Holm's adjustment over the len(pairs) tests, and
pgn.experiments.paired.verdict_mean's verdict on "the reference returns more".

The t test rather than the sign test of pgn.experiments.compare_tables: below 6 seeds the sign
test cannot reject at 0.05 at all (its smallest two-sided p is 2 / 2^n).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from pgn.experiments.paired import holm, paired_t, verdict_mean

KEYS = ("environment", "seeds", "reference", "pairs", "alpha")


def is_plan(path: Path) -> bool:
    """Whether the pre-registration at path is one of this module's (it names `pairs`)."""
    return "pairs" in OmegaConf.load(path)


def load_plan(path: Path) -> dict:
    """The pre-registration, checked for the keys this module reads; "file" is its file name."""
    plan = OmegaConf.to_container(OmegaConf.load(path)) | {"file": Path(path).name}
    missing = [k for k in KEYS if k not in plan]
    if missing:
        raise SystemExit(f"paired_family: {path} lacks {', '.join(missing)}")
    return plan


def differences(results: list[dict], plan: dict) -> dict[str, np.ndarray]:
    """{other: d (n,)} for each method of plan["pairs"], in the order of plan["seeds"]; a
    (method, seed) the plan names but the rows lack is an error that names it."""
    final = {(r["method"], r["seed"]): r["return"] for r in results
             if r["env"] == plan["environment"]}  # fmt: skip
    wanted = [(m, s) for m in (plan["reference"], *plan["pairs"]) for s in plan["seeds"]]
    absent = [key for key in wanted if key not in final]
    if absent:
        raise SystemExit(f"paired_family: {plan['file']} needs runs the rows lack: {absent}")
    ref = np.array([final[(plan["reference"], s)] for s in plan["seeds"]])
    return {m: ref - np.array([final[(m, s)] for s in plan["seeds"]]) for m in plan["pairs"]}


def report(results: list[dict], plan: dict) -> str:
    """The primary test's table as markdown, one row a pair."""
    tests = {m: paired_t(d) for m, d in differences(results, plan).items()}
    adjusted = holm([t.p for t in tests.values()])
    seeds = plan["seeds"]
    contiguous = seeds == list(range(seeds[0], seeds[0] + len(seeds)))
    span = f"{seeds[0]}-{seeds[-1]}" if contiguous else ", ".join(map(str, seeds))
    lines = [
        f"## Pre-registered test (docs/preregistration/{plan['file']})", "",
        f"{plan['environment']}, seeds {span} (n = {len(seeds)}): {plan['reference']} against "
        f"each of {len(tests)} methods, d = reference - other in final return; paired t, "
        f"two-sided, Holm over the {len(tests)}; verdict on '{plan['reference']} returns more' "
        f"at alpha {plan['alpha']:g}.", "",
        "| paired difference | seeds | mean [95% t interval] | s.d. | t p | Holm p | verdict |",
        "|---|---|---|---|---|---|---|",
    ]  # fmt: skip
    for (method, t), p in zip(tests.items(), adjusted, strict=True):
        lines.append(
            f"| {plan['reference']} - {method} | {len(seeds)} | {t.mean:+.1f} [{t.low:+.1f}, "
            f"{t.high:+.1f}] | {t.sd:.1f} | {t.p:.3g} | {p:.3g} "
            f"| {verdict_mean(t.mean, p, plan['alpha'])} |"
        )
    return "\n".join(lines) + "\n"
