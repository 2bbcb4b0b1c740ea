"""The claims report's exact checks: properties of the paper's quantities computed exactly on
instances drawn here (seeded), each reported as its worst case against a stated tolerance; and the
natural-step claim, which docs/preregistration/claims.yaml states and judges.

    h2_semidefinite        H2 <= 0 (Gibbs, rewards >= 0; Gaussian mean block, sigma fixed)
    affine_invariance      p(A^-1 w) under phi -> A^T phi is A^-1 p(w) (approximate Newton, natural)
    em_equals_newton_step  EM's M-step is approximate Newton with alpha = 1 when log pi is
                           quadratic in w (the arm with sigma fixed); not for a Gibbs policy
    decomposition          H = H1' + H2 + H12 + H12^T
    natural_step           alpha = 1 on the arm with sigma fixed (the claim), and the Gibbs
                           measurement near interior maximisers (a finding)
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.optimize import minimize, minimize_scalar

from pgn import exact
from pgn.core.seeds import generator
from pgn.directions import approximate_newton, em, natural
from pgn.envs.tabular import gibbs_observer, random_mdp
from pgn.estimators.exact_gaussian import gaussian
from pgn.estimators.exact_tabular import cross_terms, solve_chain
from pgn.estimators.gaussian_marginals import objective as arm_objective
from pgn.experiments.claim_rows import Row
from pgn.experiments.paired import median_interval
from pgn.policies import GibbsPolicy, LinearGaussianPolicy
from pgn.tasks.arm import ArmEnvConfig, initial_policy, random_problem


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
            "max eigenvalue of H2 / max |H2|; holds below 1e-12",
            f"{worst:.2g}",
            "exact",
            "20",
            "holds" if worst <= tolerance else "fails",
        ),
        Row(
            "H2 is negative semidefinite (linear-Gaussian policy, sigma fixed)",
            "exact Gaussian, 10 arm instances (H = 30), random gains",
            "max eigenvalue of H2's (K, m) block / max |block|",
            f"{mean_block:.2g}",
            "exact",
            "10",
            "holds" if mean_block <= tolerance else "fails",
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
            "holds" if worst_an < 1e-8 else "fails",
        ),
        Row(
            "(reference) the natural gradient direction is affine invariant",
            "exact tabular, the same instances",
            "the same error",
            f"{worst_ng:.2g}",
            "exact",
            "10",
            "holds" if worst_ng < 1e-8 else "fails",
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
            "max |p_EM - p_AN| / |p_AN| on (K, m); holds below 1e-6 (cond(-H2) reaches 1e8)",
            f"{worst:.2g}",
            "exact",
            "10",
            "holds" if worst < 1e-6 else "fails",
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


def natural_step_gibbs() -> list[Row]:
    """A finding, not a test of the claim (log pi of a Gibbs policy is not quadratic in w, and its
    -H2 = sum_s d(s) V(s) F_s scales with the rewards' level): near a maximiser (w* + N(0, 0.25 I),
    on MDPs whose maximiser is interior) the line-optimal alpha* = argmax U(w + alpha p), alpha in
    [0, 20], for approximate Newton and natural gradient."""
    found, ratios = {"approximate_newton": [], "natural": []}, []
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
            for name, direction in found.items():
                p = (approximate_newton if name == "approximate_newton" else natural)(stats).vector
                if name == "approximate_newton":  # on a quadratic U, alpha* = p'H2p / p'Hp
                    ratios.append((p @ stats.h2 @ p / (p @ stats.hessian @ p)).item())

                def line(a, p=p, mdp=mdp, features=features, w=w):
                    return -_objective(mdp, features, w + a * p)

                direction.append(minimize_scalar(line, bounds=(0, 20), method="bounded").x)
    ratio = median_interval(np.array(ratios))
    curvature = Row(
        "(finding) along approximate Newton's direction, H2 curves more than H",
        f"exact tabular, the same {len(ratios)} points",
        "median p^T H2 p / p^T H p (alpha* of the quadratic model of U along p)",
        f"{ratio.median:.3g}",
        f"[{ratio.low:.3g}, {ratio.high:.3g}]",
        str(len(ratios)),
        "reported",
    )
    return [
        Row(
            f"(finding) the line-optimal step of {label} for a Gibbs policy",
            f"exact tabular, {len(INTERIOR)} MDPs with an interior maximiser w*, 5 points "
            "w* + N(0, 0.25 I) each",
            "median of alpha* = argmax U(w + alpha p), alpha in [0, 20] (the upper end may be the "
            "search bound)",
            f"{interval.median:.3g}",
            f"[{interval.low:.3g}, {interval.high:.3g}]",
            str(len(steps)),
            "reported",
        )
        for label, steps in (
            ("approximate Newton", found["approximate_newton"]),
            ("natural gradient", found["natural"]),
        )
        for interval in [median_interval(np.array(steps))]
    ] + [curvature]


def step_verdict(increased: int, count: int, interval, accept: tuple[float, float]) -> str:
    """The plan's rule: supported if U rose on all `count` instances and the median alpha*'s
    interval lies inside `accept`; not supported if U fell (or stayed) on one, or the interval
    lies wholly outside; inconclusive otherwise (an interval too wide to decide)."""
    low, top = accept
    if increased == count and low <= interval.low and interval.high <= top:
        return "supported"
    if increased < count or interval.high < low or interval.low > top:
        return "not supported"
    return "inconclusive"


def natural_step_arm(plan: dict) -> tuple[list[Row], dict]:
    """The natural-step claim as docs/preregistration/claims.yaml (`natural_step`) states it: on
    the arm with sigma fixed (log pi quadratic in the gains, where EM's M-step is the approximate
    Newton step with alpha = 1), at w = the supplement's start (seeded 9100 + i) with its gains
    moved by N(0, 0.25) (9200 + i) on problem 9000 + i: (a) does U(w + p_AN) > U(w), and (b) the
    line-optimal alpha* = argmax U(w + alpha p_AN) over the plan's search range, an alpha* at its
    upper bound censored there. Returns the claim's row and the per-instance values (U(w + p_AN) /
    U(w), alpha*)."""
    count, high = plan["instances"], plan["search_high"]
    env = ArmEnvConfig(horizon=30)
    policy = LinearGaussianPolicy(2 * env.links, env.links)
    rises, steps = [], []
    for i in range(count):
        problem = random_problem(env, generator(9000 + i))
        w = initial_policy(env, generator(9100 + i))
        w[:-1] += 0.5 * torch.randn(len(w) - 1, generator=generator(9200 + i), dtype=torch.float64)
        stats = gaussian(problem, w, with_hessian=False)
        p = torch.zeros_like(w)
        p[:-1] = approximate_newton(stats.restricted(torch.arange(len(w) - 1))).vector

        def u(a, w=w, p=p, problem=problem):
            return arm_objective(problem, policy, w + a * p).item()

        rises.append(u(1.0) / u(0.0))
        found = minimize_scalar(lambda a: -u(a), bounds=(0.0, high), method="bounded")
        steps.append(min(float(found.x), high))
    interval = median_interval(np.array(steps))
    low, top = plan["accept"]
    increased = sum(r > 1 for r in rises)
    verdict = step_verdict(increased, count, interval, (low, top))
    censored = sum(a >= high - 1e-3 for a in steps)
    row = Row(
        "alpha = 1 is approximate Newton's natural step where log pi is quadratic in w",
        f"exact Gaussian, {count} arm instances (H = 30), sigma fixed",
        f"U(w + p_AN) > U(w) on {increased}/{count} (median ratio {np.median(rises):.3g}, "
        f"secondary); median alpha* = argmax U(w + alpha p_AN), "
        f"alpha in [0, {high:g}] ({censored} at the bound); supported if U rises on all and the "
        f"interval lies in [{low:g}, {top:g}]",
        f"{interval.median:.3g}",
        f"[{interval.low:.3g}, {interval.high:.3g}]",
        str(count),
        verdict,
    )
    return [row], {"ratio": rises, "alpha_star": steps}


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
            "holds" if worst < 1e-9 else "fails",
        )
    ]
