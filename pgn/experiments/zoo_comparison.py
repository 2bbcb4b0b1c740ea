"""The pre-registered MuJoCo comparison at 1,000,000 steps (docs/preregistration/mujoco_1m.yaml)
from its records: pgn's natural gradient against the zoo's TRPO (TOST), approximate Newton
against it (a non-inferiority margin, and the IQM of normalised scores), wall time, and the
published scores beside.

    python -m pgn.experiments.zoo_comparison --commit SHA
        [--plan docs/preregistration/mujoco_1m.yaml] [--rows docs/results/data/mujoco_1m.jsonl]
        [--published docs/results/data/published_mujoco.yaml] [--out docs/results/mujoco_1m.md]

The plan is enforced: a run it names without a record is "not run", an environment with one
is tested on none of its pairs, and a record made by another commit than `--commit` (the
plan's) or with uncommitted changes is set aside as not the plan's, each named.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import yaml
from scipy import stats

from pgn.experiments.margins import equivalence, non_inferiority

PLAN = Path("docs/preregistration/mujoco_1m.yaml")
ROWS = Path("docs/results/data/mujoco_1m.jsonl")
PUBLISHED = Path("docs/results/data/published_mujoco.yaml")


def planned(plan: dict, rows: list[dict], commit: str) -> tuple[dict, list[str]]:
    """{(env, role, seed): row} of the plan's runs whose record is the plan's, and the
    problems: runs not run, records of another commit or dirty."""
    roles = {name: role for role, name in plan["methods"].items()}
    found, problems = {}, []
    for row in rows:
        role = roles.get(row["method"])
        seeds = plan["environments"].get(row["env"], [])
        if role is None or row["seed"] not in seeds:
            continue
        if row.get("commits") != [commit] or row.get("dirty") is not False:
            problems.append(
                f"{row['env']} {row['method']} seed {row['seed']}: made by "
                f"{row.get('commits')} (dirty {row.get('dirty')}), not the plan's"
            )
            continue
        found[(row["env"], role, row["seed"])] = row
    for env, seeds in plan["environments"].items():
        for role, name in plan["methods"].items():
            for seed in seeds:
                if (env, role, seed) not in found:
                    problems.append(f"{env} {name} seed {seed}: not run")
    return found, problems


def complete(plan: dict, found: dict) -> list[str]:
    """The environments every planned run of which has its record."""
    return [
        env
        for env, seeds in plan["environments"].items()
        if all((env, r, s) in found for r in plan["methods"] for s in seeds)
    ]


def finals(plan: dict, found: dict, env: str, role: str) -> np.ndarray:
    """Final returns (seeds,) of `role` on env, in the plan's seed order."""
    return np.array([found[(env, role, s)]["return"] for s in plan["environments"][env]])


def stratified_iqm(by_env: list[np.ndarray], reps: int, seed: int) -> tuple[float, float, float]:
    """The IQM of the pooled scores, with the percentile interval of `reps` resamples drawn
    within each environment (its runs with replacement): (IQM, low, high) at 95%."""
    iqm = lambda x: float(stats.trim_mean(x, 0.25))  # noqa: E731  (rliable's aggregate_iqm)
    draws = np.random.default_rng(seed)
    boot = [iqm(np.concatenate([draws.choice(x, len(x)) for x in by_env])) for _ in range(reps)]
    return iqm(np.concatenate(by_env)), *map(float, np.percentile(boot, [2.5, 97.5]))


def means_table(plan: dict, found: dict) -> list[str]:
    """Every method's final return on each environment (mean ± s.e. over its seeds so far) and
    its median seconds per 100,000 steps."""
    lines = [
        "| environment | method | seeds | final return (mean ± s.e.) | seconds / 100k (median) |",
        "|---|---|---|---|---|",
    ]
    for env in plan["environments"]:
        for role, name in plan["methods"].items():
            got = [found[k] for k in found if k[0] == env and k[1] == role]
            if not got:
                lines.append(f"| {env} | {name} | 0 | not run | - |")
                continue
            r = np.array([g["return"] for g in got])
            se = r.std(ddof=1) / len(r) ** 0.5 if len(r) > 1 else float("nan")
            pace = np.median([1e5 * g["seconds"] / g["steps"] for g in got])
            lines.append(f"| {env} | {name} | {len(r)} | {r.mean():.1f} ± {se:.1f} | {pace:.0f} |")
    return lines


def margin_table(plan: dict, found: dict, envs: list[str], role: str) -> list[str]:
    """`role` - TRPO (zoo) on each complete environment: natural gradient's TOST within 10%
    of TRPO's mean, approximate Newton's lower end against -5% of it."""
    lines = ["| environment | mean [interval] | margin | verdict |", "|---|---|---|---|"]
    for env in envs:
        trpo = finals(plan, found, env, "trpo")
        d = finals(plan, found, env, role) - trpo
        if role == "natural":
            t = equivalence(d, 0.10 * trpo.mean(), plan["alpha"])
        else:
            t = non_inferiority(d, 0.05 * trpo.mean())
        lines.append(
            f"| {env} | {t.mean:+.1f} [{t.low:+.1f}, {t.high:+.1f}] | ±{t.margin:.1f} "
            f"| {t.verdict} |"
        )
    return lines


def iqm_table(plan: dict, found: dict, envs: list[str]) -> list[str]:
    """Each method's IQM of TRPO-normalised scores over all its runs, stratified bootstrap."""
    boot, lines = plan["bootstrap"], ["| method | IQM [95% interval] |", "|---|---|"]
    for role, name in plan["methods"].items():
        scaled = [
            finals(plan, found, e, role) / finals(plan, found, e, "trpo").mean() for e in envs
        ]
        iqm, low, high = stratified_iqm(scaled, int(boot["reps"]), int(boot["seed"]))
        lines.append(f"| {name} | {iqm:.3f} [{low:.3f}, {high:.3f}] |")
    return lines


def published_table(published: dict) -> list[str]:
    lines = ["| algorithm | environment | source | mean ± s.d. |", "|---|---|---|---|"]
    for algorithm, table in published["scores"].items():
        for env, sources in table.items():
            for source, (mean, sd) in sources.items():
                spread = "" if sd is None else f" ± {sd}"
                lines.append(f"| {algorithm} | {env} | {source} | {mean}{spread} |")
    return lines


def report(plan: dict, rows: list[dict], commit: str, published: dict) -> str:
    found, problems = planned(plan, rows, commit)
    envs = complete(plan, found)
    level = 100 * (1 - 2 * plan["alpha"])
    lines = [
        "# MuJoCo at 1,000,000 steps: approximate Newton against the zoo's TRPO and PPO",
        "",
        f"Pre-registered in `{PLAN}`; the plan's commit `{commit}`. Written by "
        f"`python -m pgn.experiments.zoo_comparison` from the records in `{ROWS}`. Final "
        "return: 32 fresh episodes of the stochastic policy.",
        "",
        *means_table(plan, found),
        "",
        f"**Parity** (natural gradient - TRPO (zoo), TOST within 10% of TRPO's mean, the "
        f"{level:.0f}% paired t interval):",
        "",
        *margin_table(plan, found, envs, "natural"),
        "",
        "**Approximate Newton - TRPO (zoo)** (the 95% paired t interval's lower end above -5% "
        "of TRPO's mean; its margin is that 5%):",
        "",
        *margin_table(plan, found, envs, "approximate_newton"),
    ]
    if envs == list(plan["environments"]):
        lines += [
            "",
            "IQM of scores normalised by TRPO (zoo)'s mean on each environment, over "
            "all runs, with the stratified-bootstrap 95% interval:",
            "",
            *iqm_table(plan, found, envs),
        ]
    lines += [
        "",
        f"Published scores at 1M steps, each with its protocol (`{PUBLISHED}`): not on "
        "v5, not on this machine, not tests.",
        "",
        *published_table(published),
        "",
        "Not run or set aside:" if problems else "Every planned run is the plan's.",
        "",
    ]
    lines += [f"- {problem}" for problem in problems[:50]]
    if len(problems) > 50:
        lines.append(f"- ... and {len(problems) - 50} more")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pgn.experiments.zoo_comparison")
    parser.add_argument("--commit", required=True, help="the plan's commit (its records')")
    parser.add_argument("--plan", type=Path, default=PLAN)
    parser.add_argument("--rows", type=Path, default=ROWS)
    parser.add_argument("--published", type=Path, default=PUBLISHED)
    parser.add_argument("--out", type=Path, default=Path("docs/results/mujoco_1m.md"))
    args = parser.parse_args(argv)
    rows = [json.loads(line) for line in args.rows.read_text().splitlines() if line.strip()]
    text = report(
        yaml.safe_load(args.plan.read_text()),
        rows,
        args.commit,
        yaml.safe_load(args.published.read_text()),
    )
    args.out.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
