"""The claims report: each claim of Furmston & Barber (2012) and its journal version, the statistic
that tests it, its estimate, a 95% interval, the number of paired instances, and a verdict.

    python -m pgn.experiments.claims SWEEPS_DIR OUT.md   (make reproduce: runs/reproduce/claims.md)

Two kinds of row.

Comparisons ("A beats B") read the sweeps of `make reproduce`. Optimisers are paired on what they
share: the instance, its start and every random number. Per experiment the statistic is
    tabular   log(U_A / U_B) of the final exact U, tied within 1e-9  (higher is better)
    tetris    log(L_A / L_B) of the final Gibbs lines per game on fresh games
    nonlinear U_A - U_B of the final U on fresh trajectories, each at its tuned step scale
    arm       seconds (or iterations) to 99% of the instance's best U, never = inf (lower)
The estimate is the median paired difference and the interval the distribution-free one that
inverts the sign test (pgn.experiments.paired.median_interval; none below 6 pairs). The verdict
is the sign test's, Holm-adjusted within the experiment's family of comparisons
(pgn.experiments.paired.verdict):
"supported" if A wins significantly more pairs, "not supported" if it loses significantly more,
"inconclusive" otherwise.

Exact checks compute a property on instances drawn here (seeded), and report the worst case; the
verdict is "supported" when the worst case is within the tolerance the row states.
"""

from __future__ import annotations

import argparse
import json
import math
from collections import defaultdict
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np
import torch
from scipy.optimize import minimize, minimize_scalar

from pgn import exact
from pgn.core.seeds import generator
from pgn.directions import approximate_newton, em, natural
from pgn.envs.tabular import gibbs_observer, random_mdp
from pgn.estimators.exact_gaussian import gaussian
from pgn.estimators.exact_tabular import cross_terms, solve_chain
from pgn.experiments import nonlinear as report_nonlinear
from pgn.experiments import tetris_claim, tetris_directions
from pgn.experiments.arm import arm_runs
from pgn.experiments.paired import family, median_interval
from pgn.experiments.runs import load_runs, markdown_row
from pgn.policies import GibbsPolicy
from pgn.tasks.arm import ArmEnvConfig, initial_policy, random_problem

AN, DIAG, GN = "approximate_newton", "diagonal_newton", "gauss_newton"
# (A, B): the pairs each experiment's family compares, A expected to win
FAMILY = (
    (AN, "steepest"),
    (AN, "natural"),
    (AN, "em"),
    (DIAG, "steepest"),
    (GN, AN),  # the journal: does the first Gauss-Newton method beat or trail the second?
)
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


def _fmt(x: float) -> str:
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.3g}"


def compare(
    experiment: str,
    values: dict,
    statistic: str,
    higher: bool,
    figure: str,
    pairs=FAMILY,
    resolution: float = 0.0,
):
    """Rows for one experiment's family. values: {optimiser: {instance: metric}}; pairs within
    `resolution` tie (pgn.experiments.paired)."""
    found = []
    for a, b in pairs:
        shared = sorted(set(values.get(a, {})) & set(values.get(b, {})))
        if shared:
            va = np.array([values[a][i] for i in shared], dtype=float)
            vb = np.array([values[b][i] for i in shared], dtype=float)
            found.append(((a, b), va, vb))
    rows = []
    for c in family(found, higher, resolution):
        (a, b), interval, test = c.name, c.interval, c.sign
        ci = (
            "n < 6"
            if math.isnan(interval.coverage)
            else f"[{_fmt(interval.low)}, {_fmt(interval.high)}]"
        )
        rows.append(
            Row(
                f"{NAMES.get(a, a)} beats {NAMES.get(b, b)}",
                experiment,
                f"{statistic}; sign test {test.wins}/{test.losses}/{test.ties} (won/lost/tied), "
                f"p {test.p:.3g}, Holm {c.holm_p:.3g}",
                _fmt(interval.median),
                ci,
                str(len(c.differences)),
                c.verdict,
                figure,
            )
        )
    return rows


def _final_by(runs, key, value, where=lambda r: True):
    out = defaultdict(dict)
    for run in runs:
        if run["summary"] is not None and where(run):
            out[run[key]][run["repetition"]] = value(run)
    return out


# final log U of two runs that reached the same optimum of the exact objective differ by rounding
# (1e-15 to 1e-13 measured); any difference that is an outcome is far above this
LOG_U_TIE = 1e-9


def tabular_rows(sweep: Path) -> list[Row]:
    """sweep: make reproduce's tabular sweep (12 states), or one per size, tabular_S<S>."""
    runs = load_runs(sweep)
    size = f" S={sweep.name.split('_S')[1]}" if "_S" in sweep.name else ""
    rows = []
    for estimator in ("exact", "forward"):
        values = _final_by(
            runs,
            "optimiser",
            lambda r: math.log(r["summary"]["objective"]),
            lambda r, e=estimator: r["estimator"] == e,
        )
        rows += compare(
            f"tabular{size}, {estimator} statistics",
            values,
            f"median log(U_A / U_B), final exact U (within {LOG_U_TIE:g}: tied)",
            True,
            f"{sweep.name}.png",  # the figure reproduce writes beside this sweep's report
            resolution=LOG_U_TIE,
        )
    return rows


def tetris_rows(sweep: Path) -> list[Row]:
    runs = load_runs(sweep)
    values = _final_by(runs, "optimiser", lambda r: math.log(r["summary"]["objective"]))
    return compare(
        "Tetris (tetris_small)",
        values,
        "median log(L_A / L_B), final Gibbs lines per game",
        True,
        "tetris.png",
    )


def tetris_claim_rows(sweep: Path, name: str = "tetris_claim") -> list[Row]:
    """tetris_claim (pgn.experiments.tetris_claim) or its variant `name` (its --out's name):
    approximate Newton against each optimiser at iterations 12 and 30, on the paired t of
    log(1 + lines per game), Holm within a mark; on all repetitions, then on the replication's
    alone (when it has two or more)."""
    values = tetris_claim.scores(sweep)
    since = tetris_claim.REPLICATION
    rows = []
    for first, label in ((0, ""), (since, f", repetitions {since} on alone")):
        for mark in tetris_claim.MARKS:
            for e in tetris_claim.pairs(values, mark, first):
                t = e["t"]
                rows.append(
                    Row(
                        f"{NAMES[AN]} beats {NAMES.get(e['other'], e['other'])}",
                        f"Tetris ({name}{label}), iteration {mark}",
                        f"ratio of 1 + lines per game, exp(mean paired log difference); paired t p "
                        f"{t.p:.3g}, Holm {e['holm']:.3g}; sign test {e['sign'].wins}/"
                        f"{e['sign'].losses}",
                        f"{math.exp(t.mean):.3g}",
                        f"[{math.exp(t.low):.3g}, {math.exp(t.high):.3g}]",
                        str(e["n"]),
                        e["verdict"],
                        f"{name}.png",
                    )
                )
    return rows


def tetris_direction_rows(policies: Path) -> list[Row]:
    """tetris_directions (pgn.experiments.tetris_directions): approximate Newton's held-out gain
    against each direction's at fixed policies, and how far apart it and natural gradient are."""
    records = [json.loads(p.read_text()) for p in sorted(policies.glob("*.json"))]
    if not records:
        return []
    gains = {n: {r["index"]: r["gain"][n] for r in records} for n in tetris_directions.COMPARED}
    rows = compare(
        "Tetris, fixed policies (tetris_directions)",
        gains,
        "median paired difference of held-out gain log((1 + L*) / (1 + L0))",
        True,
        "tetris_directions.png",
        pairs=[(AN, other) for other in ("steepest", "natural", DIAG)],
    )
    angles = [r["agreement"]["angle/natural-approximate_newton"] for r in records]
    residuals = [r["agreement"]["h2_fisher_residual"] for r in records]
    rows.append(
        Row(
            "(finding) approximate Newton and natural gradient nearly coincide on Tetris",
            "Tetris, fixed policies (tetris_directions)",
            "median angle between the two directions on the same games; ||(-H2)/c - G|| / ||G||",
            f"{np.median(angles):.2g} degrees",
            f"residual {min(residuals):.2g} .. {max(residuals):.2g}",
            str(len(records)),
            "reported",
            "tetris_directions.png",
        )
    )
    return rows


def nonlinear_rows(sweep: Path) -> list[Row]:
    """Each optimiser at the step scale that was best on the tuning repetitions, compared on the
    others (so choosing the scale does not favour anyone on the compared repetitions)."""
    runs = [r for r in load_runs(sweep) if r["summary"] is not None]
    values = {
        name: {r["repetition"]: r["summary"]["objective"] for r in group}
        for name, group in report_nonlinear.chosen(runs).items()
    }
    return compare(
        "nonlinear (nonlinear_small)",
        values,
        "median U_A - U_B, final U on fresh trajectories, scales tuned on other repetitions",
        True,
        "nonlinear.png",
    )


def arm_rows(sweep: Path) -> list[Row]:
    runs = arm_runs(sweep)
    rows = []
    family = (*FAMILY, (AN, "newton"))  # the paper's pairs, and Newton: pgn's extras are not claims
    for noise in ("fixed", "learned", "two_phase"):
        for metric, label in (("reach_seconds", "seconds"), ("reach_iteration", "iterations")):
            values = _final_by(
                runs, "optimiser", lambda r, m=metric: r[m], lambda r, n=noise: r["noise"] == n
            )
            rows += compare(
                f"arm, sigma {noise}",
                values,
                f"median difference in {label} to 99% of best U (never = inf)",
                False,
                "arm.png",
                family,
            )
    return rows


# ---------------------------------------------------------------- exact checks


def _tabular_instances(count: int, seed: int, d: int = 5):
    for i in range(count):
        mdp, features = random_mdp(
            10, 3, d, 0.85, generator(seed + i), branching=3, reward_density=0.5
        )
        yield (
            mdp,
            features,
            torch.randn(d, generator=generator(seed + 100 + i), dtype=torch.float64),
        )


def h2_semidefinite() -> list[Row]:
    """H2 <= 0 for Gibbs policies (non-negative rewards) and for the Gaussian policy's mean block
    (fixed sigma); with rho = log sigma learned, H2 is not semidefinite in general."""
    worst = max(
        (torch.linalg.eigvalsh(s.h2).max() / s.h2.abs().max()).item()
        for s in (exact.tabular(m, f, w) for m, f, w in _tabular_instances(20, 1000))
    )
    env = ArmEnvConfig(horizon=30)
    mean_block, indefinite = -np.inf, 0
    for i in range(10):
        problem = random_problem(env, generator(2000 + i))
        w = initial_policy(env, generator(2100 + i))
        w[:-1] += 0.5 * torch.randn(len(w) - 1, generator=generator(2200 + i), dtype=torch.float64)
        h2 = gaussian(problem, w, with_hessian=False).h2
        block = h2[:-1, :-1]
        mean_block = max(
            mean_block, (torch.linalg.eigvalsh(block).max() / block.abs().max()).item()
        )
        indefinite += int(torch.linalg.eigvalsh(h2).max() > 1e-12 * h2.abs().max())
    tolerance = 1e-12
    return [
        Row(
            "H2 is negative semidefinite (Gibbs policy, rewards >= 0)",
            "exact tabular, 20 random MDPs and parameters",
            "max eigenvalue of H2 / max |H2|; supported below 1e-12",
            f"{worst:.2g}",
            "exact",
            "20",
            "supported" if worst <= tolerance else "not supported",
        ),
        Row(
            "H2 is negative semidefinite (linear-Gaussian policy, sigma fixed)",
            "exact Gaussian, 10 arm instances (H = 30), random gains",
            "max eigenvalue of H2's (K, m) block / max |block|",
            f"{mean_block:.2g}",
            "exact",
            "10",
            "supported" if mean_block <= tolerance else "not supported",
        ),
        Row(
            "(finding) H2 with rho = log sigma learned, which no theorem makes semidefinite",
            "exact Gaussian, the same 10 instances",
            "instances whose full H2 has a positive eigenvalue",
            f"{indefinite}/10",
            "exact",
            "10",
            "reported",
        ),
    ]


def affine_invariance() -> list[Row]:
    """Features phi -> A^T phi (w -> A^-1 w): approximate Newton's direction maps to A^-1 p, so
    the policies it visits are the same; natural gradient's too, steepest ascent's not."""
    worst_an, worst_ng = 0.0, 0.0
    for i, (mdp, features, w) in enumerate(_tabular_instances(10, 3000)):
        A = torch.randn(5, 5, generator=generator(3100 + i), dtype=torch.float64) + 2 * torch.eye(5)
        moved = features @ A
        base, after = (
            exact.tabular(mdp, features, w),
            exact.tabular(mdp, moved, torch.linalg.solve(A, w)),
        )
        for direction, worst in ((approximate_newton, "an"), (natural, "ng")):
            p, q = direction(base).vector, direction(after).vector
            error = (torch.linalg.norm(torch.linalg.solve(A, p) - q) / torch.linalg.norm(q)).item()
            if worst == "an":
                worst_an = max(worst_an, error)
            else:
                worst_ng = max(worst_ng, error)
    return [
        Row(
            "the approximate Newton direction is affine invariant",
            "exact tabular, 10 MDPs, random invertible A",
            "max |A^-1 p(w) - p'(A^-1 w)| / |p'|",
            f"{worst_an:.2g}",
            "exact",
            "10",
            "supported" if worst_an < 1e-8 else "not supported",
        ),
        Row(
            "(reference) the natural gradient direction is affine invariant",
            "exact tabular, the same instances",
            "the same error",
            f"{worst_ng:.2g}",
            "exact",
            "10",
            "supported" if worst_ng < 1e-8 else "not supported",
        ),
    ]


def em_equals_newton_step() -> list[Row]:
    """With sigma fixed, log pi is quadratic in (K, m): EM's M-step is the approximate Newton step
    with alpha = 1 on that block. For a Gibbs policy (not quadratic) they differ."""
    env = ArmEnvConfig(horizon=30)
    worst = 0.0
    for i in range(10):
        problem = random_problem(env, generator(4000 + i))
        w = initial_policy(env, generator(4100 + i))
        stats = gaussian(problem, w, with_hessian=False)
        free = torch.arange(len(w) - 1)
        p_an = approximate_newton(stats.restricted(free)).vector
        p_em = em(stats, w).vector[free]
        worst = max(worst, (torch.linalg.norm(p_em - p_an) / torch.linalg.norm(p_an)).item())
    gibbs = []
    for mdp, features, w in _tabular_instances(10, 5000):
        stats = exact.tabular(mdp, features, w)
        p_an, p_em = approximate_newton(stats).vector, em(stats, w).vector
        gibbs.append((torch.linalg.norm(p_em - p_an) / torch.linalg.norm(p_an)).item())
    return [
        Row(
            "EM equals approximate Newton with alpha = 1 when log pi is quadratic in w",
            "exact Gaussian, 10 arm instances, sigma fixed",
            "max |p_EM - p_AN| / |p_AN| on (K, m); supported below 1e-6 (cond(-H2) reaches 1e8)",
            f"{worst:.2g}",
            "exact",
            "10",
            "supported" if worst < 1e-6 else "not supported",
        ),
        Row(
            "(contrast) for a Gibbs policy, log pi not quadratic, they differ",
            "exact tabular, 10 MDPs",
            "median |p_EM - p_AN| / |p_AN|",
            f"{np.median(gibbs):.2g}",
            f"range [{min(gibbs):.2g}, {max(gibbs):.2g}]",
            "10",
            "reported",
        ),
    ]


# random tabular MDPs (12 states, 4 actions, gamma 0.9) whose U has a maximiser inside parameter
# space: few shared features, so the best policy of the class is stochastic (seed, features)
INTERIOR = ((1, 2), (6, 2), (10, 3), (11, 2), (15, 2), (18, 2), (37, 2))


def _objective(mdp, features, w) -> float:
    obs = gibbs_observer(features, mdp.legal)(torch.arange(mdp.n_states))
    pi = GibbsPolicy(features.shape[2]).probabilities(w, obs)
    return solve_chain(mdp.P, mdp.R, mdp.p1, mdp.gamma, pi)[0].item()


def natural_step() -> list[Row]:
    """Is alpha = 1 approximate Newton's natural step? Near a maximiser (w* + N(0, 0.25 I), on MDPs
    whose maximiser is interior) the best step alpha* = argmax U(w + alpha p) along the direction;
    on a quadratic U with H = H2 it is exactly 1. Natural gradient as the reference."""
    found = {"approximate_newton": [], "natural": []}
    for seed, d in INTERIOR:
        mdp, features = random_mdp(12, 4, d, 0.9, generator(seed), branching=3, reward_density=0.4)

        def loss(x, mdp=mdp, features=features):
            stats = exact.tabular(mdp, features, torch.tensor(x))
            return -stats.objective.item(), -stats.gradient.numpy()

        best = torch.tensor(minimize(loss, np.zeros(d), jac=True, method="BFGS").x)
        for k in range(5):
            w = best + 0.5 * torch.randn(
                d, generator=generator(8000 + 10 * seed + k), dtype=torch.float64
            )
            stats = exact.tabular(mdp, features, w)
            for name, direction in (
                ("approximate_newton", approximate_newton),
                ("natural", natural),
            ):
                p = direction(stats).vector

                def line(a, p=p, mdp=mdp, features=features, w=w):
                    return -_objective(mdp, features, w + a * p)

                found[name].append(minimize_scalar(line, bounds=(0, 20), method="bounded").x)
    rows = []
    for name, steps in found.items():
        interval = median_interval(np.array(steps))
        covers = interval.low <= 1 <= interval.high
        rows.append(
            Row(
                "alpha = 1 is approximate Newton's natural step"
                if name == "approximate_newton"
                else "(reference) the same for natural gradient",
                f"exact tabular, {len(INTERIOR)} MDPs with an interior maximiser w*, 5 points "
                "w* + N(0, 0.25 I) each",
                "median of alpha* = argmax U(w + alpha p), alpha in [0, 20]; supported if the "
                "interval holds 1",
                f"{interval.median:.3g}",
                f"[{interval.low:.3g}, {interval.high:.3g}]",
                str(len(steps)),
                ("supported" if covers else "not supported")
                if name == "approximate_newton"
                else "reported",
            )
        )
    return rows


def decomposition() -> list[Row]:
    worst = 0.0
    for mdp, features, w in _tabular_instances(10, 7000):
        stats = exact.tabular(mdp, features, w)
        cross = cross_terms(mdp, features, w)
        error = (stats.hessian - stats.h1 - stats.h2 - cross - cross.T).abs().max()
        worst = max(worst, (error / stats.hessian.abs().max()).item())
    return [
        Row(
            "H = H1' + H2 + H12 + H12^T (the decomposition the Gauss-Newton methods truncate)",
            "exact tabular, 10 MDPs at random w",
            "max |H - (H1' + H2 + H12 + H12^T)| / max |H|",
            f"{worst:.2g}",
            "exact",
            "10",
            "supported" if worst < 1e-9 else "not supported",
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


# the Tetris studies that `make reproduce` does not run (their own commands), read where they
# write by default when they have been run
STUDIES = {
    "tetris_claim": (Path("runs/tetris_claim/sweep"), tetris_claim_rows),
    # the variant with the step set's one-standard-error rule, on fresh seeds (tetris_claim's doc)
    "tetris_claim_cautious": (
        Path("runs/tetris_claim_cautious/sweep"),
        partial(tetris_claim_rows, name="tetris_claim_cautious"),
    ),
    "tetris_directions": (Path("runs/tetris_directions/policies"), tetris_direction_rows),
}


def report(sweeps: Path, out: Path, studies: dict | None = None) -> str:
    """claims.md from the sweeps under `sweeps` (make reproduce's layout), the studies' outputs
    (STUDIES: {name: (directory, rows)}) where they exist, and the exact checks."""
    rows = []
    sized = sorted(sweeps.glob("tabular_S*"), key=lambda p: int(p.name.split("_S")[1]))
    for path, build in (
        *((p, tabular_rows) for p in [sweeps / "tabular", *sized]),
        (sweeps / "tetris", tetris_rows),
        (sweeps / "arm", arm_rows),
        (sweeps / "nonlinear", nonlinear_rows),
    ):
        if path.exists():
            rows += build(path)
    for directory, build in (STUDIES if studies is None else studies).values():
        if directory.exists():
            rows += build(directory)
    checks = h2_semidefinite() + affine_invariance() + em_equals_newton_step() + natural_step()
    checks += decomposition()
    counts = defaultdict(int)
    for r in rows + checks:
        counts[r.verdict] += 1
    summary = ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))
    text = (
        "# Claims\n\n"
        + f"Generated by `python -m pgn.experiments.claims` from `{sweeps}` ({summary}). How "
        "each row is tested: the docstring of `pgn/experiments/claims.py`.\n\n## Comparisons\n\n"
        + table(rows)
        + "\n## Exact checks\n\n"
        + table(checks)
    )
    out.write_text(text)
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweeps", type=Path)
    parser.add_argument("out", type=Path)
    options = parser.parse_args()
    print(report(options.sweeps, options.out))


if __name__ == "__main__":
    main()
