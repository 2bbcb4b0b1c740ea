"""Shadow directions (the config's `shadow`): other directions computed from each iteration's own
statistics and sized by the run's own step rule on the same estimate, logged beside the run's
step but never taken, so that directions are compared on the same samples along one run's path
(the paper's principle: one estimate feeds every direction; they differ only in curvature).

    pgn ... '+shadow.natural={name: natural_cg, cg_damping: 0.1, cg_iterations: 10}'

For each shadow s with direction q (from the statistics the run's direction p came from) and the
rule's step beta q, the row gets shadow/s/{size, reason, slope, ...the rule's info} and
    shadow/s/gain_linear     beta grad U . q, the step's first-order gain (the run's own is
                             step/size x direction/slope)
    shadow/s/angle           the angle in degrees between q and p
    shadow/s/metric_cosine   q.Mp / sqrt(q.Mq p.Mp), M the rule's metric (the KL's Hessian K for
                             step.kl=states), where the rule has one
Under a trust region of radius delta in M the first-order gain of any direction q is
sqrt(2 delta) grad U . q / sqrt(q.Mq), largest for q = M^-1 grad U (natural gradient when M is
the Fisher): a shadow's gain_linear against the run's tells how much of that first-order gain a
curvature gives up, and its exact surrogate gain (trust_region's surrogate_gain) what it buys.

Only step rules that draw no samples take shadows (kl_radius, trust_region, fixed and the
schedules): a shadow must not spend the run's random numbers or environment steps. A shadow
changes no number of the run (tested: its rows are the unshadowed run's plus shadow/*), and its
time is in no time/* entry. A shadow whose curvature is not finite at an iteration logs
shadow/<name>/reason = curvature_not_finite there, and the run goes on.
"""

from __future__ import annotations

from collections.abc import Callable

from omegaconf import DictConfig, OmegaConf

from pgn.core.linalg import NonFiniteCurvature
from pgn.directions import registry as directions
from pgn.directions.agreement import angle
from pgn.trainer.config import ConfigError, typed

DRAWS_NO_SAMPLES = ("kl_radius", "trust_region", "fixed", "inverse_sqrt", "linear_anneal")


def build(cfg: DictConfig) -> tuple[dict[str, Callable], frozenset]:
    """{name: (stats, params, held) -> Direction} for cfg.shadow, typed as optimisers (a misspelt
    key names shadow.<name>.<key>), and the Statistics fields they read."""
    if not cfg.shadow:
        return {}, frozenset()
    if cfg.step.name not in DRAWS_NO_SAMPLES:
        raise ConfigError(
            f"config: shadow={OmegaConf.to_container(cfg.shadow)} needs a step rule that draws "
            f"no samples, one of {list(DRAWS_NO_SAMPLES)}; step.name={cfg.step.name!r} would "
            "spend the run's samples on the shadows' steps"
        )
    chosen, needs = {}, frozenset()
    for name, node in cfg.shadow.items():
        if not isinstance(node, DictConfig):
            raise ConfigError(
                f"config: shadow.{name}={node!r} is invalid: must be an optimiser's config, "
                f"e.g. '+shadow.{name}={{name: {node}}}'"
            )
        options = typed(cfg, f"shadow.{name}", kind="optimiser")
        chosen[str(name)] = directions.build(options)
        needs |= directions.needs(options)
    return chosen, needs


def row(shadows: dict[str, Callable], stats, params, held, direction, size, metric) -> dict:
    """The shadow/* entries of one iteration's row: each shadow's direction from `stats` at
    `params` (`held` fixed, as the run's direction), size(q) -> Step the run's step rule applied
    to it as it was to `direction`, and metric: v (d,) -> M v, the rule's product, or None."""
    out = {}
    for name, choose in shadows.items():
        key = f"shadow/{name}/"
        try:
            q = choose(stats, params, held)
        except NonFiniteCurvature:  # the run goes on; this shadow has no step this iteration
            out[key + "reason"] = "curvature_not_finite"
            continue
        step = size(q)
        out.update({key + "size": step.size, key + "reason": step.reason,
                    key + "slope": q.slope, key + "gain_linear": step.size * q.slope,
                    key + "angle": angle(q.vector, direction.vector),
                    **{key + k: float(v) for k, v in step.info.items()}})  # fmt: skip
        if metric is not None:
            p, v = direction.vector, q.vector
            mp, mq = metric(p), metric(v)
            scale = ((v @ mq) * (p @ mp)).sqrt()
            cosine = (v @ mp / scale).item() if scale > 0 else float("nan")
            out[key + "metric_cosine"] = cosine
    return out
