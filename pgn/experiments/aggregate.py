"""What `make compare` reports across environments (issue 23, items 6 and 7), as its
pre-registration (docs/preregistration/gymnasium.yaml) fixes it: the targets against TRPO, the
overall approximate Newton against natural gradient test, the wall-time ratio, and rliable's
aggregates (Agarwal et al. 2021) beside the paired tests of pgn.experiments.compare.

Scores are normalised per environment, x = (R - random) / (best - random), so that 0 is a
uniformly random policy and 1 the plan's reference return. Over the M environments and N seeds
of a method (scores (N, M)):
    IQM   the mean of the middle 50% of all N M scores (rliable.metrics.aggregate_iqm)
    P(X > Y)  the mean over environments of P(x_X > x_Y) for a run of each, ties counting 1/2
          (Mann-Whitney; rliable.metrics.probability_of_improvement)
each with a 95% stratified-bootstrap interval: runs resampled within each environment
(rliable.library.get_interval_estimates, seeded from the plan: _intervals).
rliable is one of `make compare`'s own dependencies (pyproject's `compare` extra), not pgn's.
"""

from __future__ import annotations

import contextlib
import logging
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from pgn.experiments.compare_tables import comparisons, seconds_per_100k
from pgn.experiments.evaluation import episode_returns
from pgn.experiments.paired import attainable, paired_t, seeds_to_attain

PLAN = Path(__file__).resolve().parents[2] / "docs/preregistration/gymnasium.yaml"
NUMBERS = {2: "two", 3: "three", 4: "four", 5: "five"}  # the report's words for small counts
KEYS = ("environments", "seeds", "budget", "reference", "natural", "peer", "methods", "targets",
        "normalisation", "bootstrap", "alpha")  # fmt: skip


def load_plan(path: Path) -> dict:
    """The pre-registration, checked for the keys this module reads; "file" is its file name."""
    plan = OmegaConf.to_container(OmegaConf.load(path)) | {"file": Path(path).name}
    missing = [k for k in KEYS if k not in plan]
    missing += [f"normalisation.{e}" for e in plan.get("environments", [])
                if e not in plan.get("normalisation", {})]  # fmt: skip
    if missing:
        raise SystemExit(f"aggregate: {path} lacks {', '.join(missing)}")
    return plan


def random_score(env_id: str, episodes: int = 100, seed: int = 12345) -> float:
    """The mean undiscounted return of a uniformly random policy on `episodes` episodes reset
    from `seed` (the plan's normalisation lower end); its actions from torch.Generator(0)."""
    import gymnasium
    import torch

    space = gymnasium.make(env_id).action_space
    sampler = torch.Generator().manual_seed(0)

    def act(observation):
        n = observation.shape[0]
        if isinstance(space, gymnasium.spaces.Discrete):
            return torch.randint(int(space.n), (n,), generator=sampler)
        low, high = (torch.as_tensor(b, dtype=torch.float64) for b in (space.low, space.high))
        draw = torch.rand((n, *space.shape), generator=sampler, dtype=torch.float64)
        return low + (high - low) * draw

    return float(episode_returns(act, env_id, seed, episodes).mean())


def scores(results: list[dict], plan: dict) -> dict[str, np.ndarray]:
    """{method: normalised final returns (seeds, environments)}, in the plan's orders; every
    (method, environment, seed) of the plan must have its row."""
    envs, seeds = plan["environments"], plan["seeds"]
    found = {(r["method"], r["env"], r["seed"]): r["return"] for r in results}
    missing = [(m, e, s) for m in plan["methods"] for e in envs for s in seeds
               if (m, e, s) not in found]  # fmt: skip
    if missing:
        raise ValueError(f"aggregate: {len(missing)} runs of the plan lack a row: {missing[0]} ...")
    out = {}
    for method in plan["methods"]:
        raw = np.array([[found[(method, e, s)] for e in envs] for s in seeds])
        low, best = np.array([plan["normalisation"][e] for e in envs]).T
        out[method] = (raw - low) / (best - low)
    return out


@contextlib.contextmanager
def _quiet():
    """rliable logs through the logging module's functions, which give a root logger without
    handlers one bound to the sys.stderr of the moment (logging.basicConfig): a NullHandler
    there meanwhile keeps the global logging state as it was."""
    null = logging.NullHandler()
    logging.root.addHandler(null)
    try:
        yield
    finally:
        logging.root.removeHandler(null)


def _intervals(score_dict: dict, statistic, plan: dict) -> tuple[dict, dict]:
    """rliable's point estimates and 95% stratified-bootstrap intervals of statistic. The
    RandomState that rliable passes on does not reach arch's resampling (the same call gave
    other intervals), which draws from numpy's global RandomState: that is seeded from the plan
    for the call and put back as it was after it, so the intervals are the same every time."""
    from rliable import library

    boot = plan["bootstrap"]
    saved = np.random.get_state()
    np.random.seed(int(boot["seed"]))
    try:
        with _quiet():
            return library.get_interval_estimates(
                score_dict, statistic, method=boot["method"], reps=int(boot["reps"])
            )
    finally:
        np.random.set_state(saved)


def improvements(plan: dict, normalised: dict) -> dict[str, tuple[float, float, float]]:
    """{method: (P(reference > method), low, high)} for every other method of the plan."""
    from rliable import metrics

    ref = plan["reference"]
    pairs = {m: [normalised[ref], normalised[m]] for m in plan["methods"] if m != ref}
    point, interval = _intervals(pairs, metrics.probability_of_improvement, plan)
    return {m: (float(np.squeeze(point[m])), *map(float, np.ravel(interval[m]))) for m in pairs}


def verdict_interval(low: float, high: float, null: float = 0.5) -> str:
    """The plan's overall rule on an interval of P(reference > other)."""
    if low > null:
        return "supported"
    if high < null:
        return "not supported"
    return "inconclusive"


def targets_table(results: list[dict], plan: dict) -> list[str]:
    """Per environment: reference - peer, its mean and t interval against the target."""
    ref, peer = plan["reference"], plan["peer"]
    lines = ["| environment | mean [95% t interval] | target: lower end above | result |",
             "|---|---|---|---|"]  # fmt: skip
    for env_id in plan["environments"]:
        rows = {(r["method"], r["seed"]): r["return"] for r in results if r["env"] == env_id}
        d = np.array([rows[(ref, s)] - rows[(peer, s)] for s in plan["seeds"]])
        t, target = paired_t(d), plan["targets"][env_id]
        result = "met" if t.low > target else f"missed by {target - t.low:.1f}"
        lines.append(f"| {env_id} | {t.mean:+.1f} [{t.low:+.1f}, {t.high:+.1f}] "
                     f"| {target:+g} | {result} |")  # fmt: skip
    return lines


def attainability_table(results: list[dict], plan: dict) -> list[str]:
    """Per environment, how attainable its target was (read after the runs, not pre-registered):
    with the observed standard deviation of the paired differences reference - peer, the
    probability that a method exactly as good as the peer meets the target at the plan's n, and
    the seeds at which that probability reaches 0.8 (pgn.experiments.paired.attainable)."""
    ref, peer, n = plan["reference"], plan["peer"], len(plan["seeds"])
    lines = [f"| environment | s.d. of the differences | P(met) at n = {n} if as good as {peer} "
             "| seeds for P(met) = 0.8 |", "|---|---|---|---|"]  # fmt: skip
    for env_id in plan["environments"]:
        rows = {(r["method"], r["seed"]): r["return"] for r in results if r["env"] == env_id}
        sd = float(np.std([rows[(ref, s)] - rows[(peer, s)] for s in plan["seeds"]], ddof=1))
        target = plan["targets"][env_id]
        lines.append(f"| {env_id} | {sd:.1f} | {attainable(sd, target, n):.3f} "
                     f"| {seeds_to_attain(sd, target)} |")  # fmt: skip
    return lines


def natural_table(results: list[dict], plan: dict, poi: dict) -> list[str]:
    """Reference against natural gradient: each environment's verdict (the Holm family of
    compare_tables.report) and the overall probability of improvement (poi: improvements()) with its
    rule."""
    ref, other = plan["reference"], plan["natural"]
    lines = ["| environment | wins-losses | Holm p (sign) | verdict |", "|---|---|---|---|"]
    kept = [r for r in results if r["method"] in plan["methods"]]
    for env_id, c in comparisons(kept, ref):
        if c.name == other and env_id in plan["environments"]:
            lines.append(f"| {env_id} | {c.sign.wins}-{c.sign.losses} | {c.holm_p:.3g} "
                         f"| {c.verdict} |")  # fmt: skip
    p, low, high = poi[other]
    lines += ["", f"Overall, P({ref} > {other}) = {p:.3f} [{low:.3f}, {high:.3f}]: "
              f"**{verdict_interval(low, high)}**."]  # fmt: skip
    return lines


def wall_table(results: list[dict], plan: dict) -> list[str]:
    """Per environment: seconds per 100k steps of the reference and the peer, and their ratio."""
    ref, peer = plan["reference"], plan["peer"]
    lines = ["| environment | pgn s / 100k | TRPO s / 100k | ratio | result |",
             "|---|---|---|---|---|"]  # fmt: skip
    for env_id in plan["environments"]:
        own = seconds_per_100k([r for r in results if r["env"] == env_id and r["method"] == ref])
        theirs = seconds_per_100k(
            [r for r in results if r["env"] == env_id and r["method"] == peer]
        )
        ratio = own / theirs
        lines.append(f"| {env_id} | {own:.0f} | {theirs:.0f} | {ratio:.2f} "
                     f"| {'met' if ratio <= 1 else 'missed'} |")  # fmt: skip
    return lines


def aggregates_table(plan: dict, normalised: dict, poi: dict) -> list[str]:
    """Per method: IQM and mean of the normalised scores, and P(reference > method) (poi:
    improvements()), each with its 95% stratified-bootstrap interval."""
    from rliable import metrics

    both = lambda x: np.array([metrics.aggregate_iqm(x), metrics.aggregate_mean(x)])  # noqa: E731
    point, interval = _intervals(normalised, both, plan)
    lines = ["| method | IQM [95% CI] | mean [95% CI] | P(reference > method) [95% CI] |",
             "|---|---|---|---|"]  # fmt: skip
    for method in plan["methods"]:
        (iqm, mean), (low, high) = point[method], interval[method]
        p = "{:.3f} [{:.3f}, {:.3f}]".format(*poi[method]) if method in poi else "-"
        lines.append(f"| {method} | {iqm:.3f} [{low[0]:.3f}, {high[0]:.3f}] "
                     f"| {mean:.3f} [{low[1]:.3f}, {high[1]:.3f}] | {p} |")  # fmt: skip
    return lines


def profiles(plan: dict, normalised: dict, path: Path) -> None:
    """rliable's performance profiles (library.score_distributions): the share of runs whose
    normalised score exceeds tau, with 95% stratified-bootstrap bands from the plan's seed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import library, plot_utils

    taus = np.linspace(-0.1, 1.2, 66)
    profile = lambda x: library.score_distributions(x, taus)  # noqa: E731
    point, bands = _intervals(normalised, profile, plan)  # rliable's own call draws globally
    fig, ax = plt.subplots(figsize=(7, 4.5))
    colours = {m: f"C{i}" for i, m in enumerate(plan["methods"])}
    plot_utils.plot_performance_profiles(
        point, taus, performance_profile_cis=bands, colors=colours, ax=ax,
        xlabel=r"normalised score $\tau$", ylabel=r"fraction of runs with score $> \tau$",
    )  # fmt: skip
    ax.legend([plt.Line2D([0], [0], color=colours[m]) for m in plan["methods"]],
              plan["methods"], fontsize=7, loc="lower left")  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report(results: list[dict], plan: dict, figure_path: Path | None = None) -> str:
    """The pre-registered tables (targets, natural gradient, wall time) and rliable's
    aggregates, as markdown; the performance profiles drawn to figure_path if given."""
    normalised = scores(results, plan)
    poi = improvements(plan, normalised)
    if figure_path is not None:
        profiles(plan, normalised, figure_path)
    pairs = len(plan["methods"]) - 1
    bounds = ", ".join(f"{e} [{lo:g}, {hi:g}]" for e, (lo, hi) in plan["normalisation"].items())
    return "\n".join([
        f"## Targets (pre-registered: docs/preregistration/{plan['file']})", "",
        f"{plan['reference']} - {plan['peer']}, paired on seeds {plan['seeds'][0]}-"
        f"{plan['seeds'][-1]}:", "", *targets_table(results, plan), "",
        "How attainable each target was (after the runs, not pre-registered): were the paired "
        "differences as spread as observed, the probability that a method exactly as good as "
        f"{plan['peer']} meets it (pgn.experiments.paired.attainable):", "",
        *attainability_table(results, plan), "",
        f"{plan['reference']} against {plan['natural']} on the same estimator (the sign test, "
        f"Holm across the environment's {NUMBERS.get(pairs, pairs)} pairs; the overall "
        "probability of improvement on normalised scores):", "",
        *natural_table(results, plan, poi), "",
        "Training wall time, the reference against TRPO, side by side in this run:", "",
        *wall_table(results, plan), "",
        "## Aggregates across the environments (rliable)", "",
        f"Normalised score (R - random) / (best - random), [random, best]: {bounds}. Intervals: "
        f"stratified bootstrap, {plan['bootstrap']['reps']:,} replications, "
        f"{plan['bootstrap']['method']}.", "",
        *aggregates_table(plan, normalised, poi), "",
        *([f"Performance profiles: [{figure_path.name}]({figure_path.name})."]
          if figure_path is not None else []),
    ]) + "\n"  # fmt: skip
