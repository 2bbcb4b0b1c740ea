"""pgn's natural gradient with its trust region against sb3-contrib's TRPO on the same batch,
stage by stage.

    python -m pgn.experiments.trpo_parity --env Hopper-v5 [...] [--iterations 3] [--seed 0]
        [--out REPORT.md] [pgn overrides ...]   e.g. env.n_steps=1024 (TRPO follows the mapped
                                                keys, TRPO_KEYS; others, step.damping=0, not)

sb3-contrib's TRPO is built from pgn's config (`env=gymnasium optimiser=natural_network
step=trust_region` and the overrides: TRPO_KEYS maps each key to TRPO's argument), collects its
rollouts and trains on them with its own code, in float64 (its policy cast to double, a rollout
buffer of float64, observations rounded to float32 as its policies read them). pgn reads each
rollout as a pgn.estimators.step_batches.StepBatch with the same weights and computes every
stage with its own code; each stage's relative difference |pgn - sb3| / |sb3| (Euclidean norms)
must be at most TOLERANCE:
    values        V(s_t) of the batch's states, from the critic both hold
    bootstrap     r_t + gamma V(s'_t) at the truncated steps (TRPO adds it to the reward)
    advantages    GAE(lambda) advantages, then normalised over the batch
    gradient      the surrogate's gradient (the right-hand side of TRPO's CG)
    fisher        the damped Fisher-vector product, along the gradient and along a random vector
    direction     CG's direction at TRPO's iterations (its residual rule stops it there), from
                  TRPO's start x_0 = 1e-4 N(0, I)
    scale         the step to the KL radius, sqrt(2 max_kl / s^T (F + lambda I) s)
    step          the line search's accepted step (0 if it accepts none)
    critic        the value network after its update (TRPO's minibatch orders replayed)
Three rows more, not stages (INFORMATIVE): whether pgn's own stopping rule stops CG at TRPO's
iteration (|r|^2 < 1e-10 is a threshold: a residual at it can fall either side by rounding), how
far pgn's own direction, CG from x_0 = 0, lies from TRPO's, and CG's rounding floor on the batch
(how far pgn's direction moves when each product is perturbed by 1e-15 relative noise): a
direction stage cannot agree more closely than CG's own sensitivity to float64's rounding.
Iterations after the first compare again on the next batch, TRPO's policy having taken its
step and pgn's critic its own updates (its Adam state carried).

Needs stable-baselines3 and sb3-contrib (the compare and dev extras).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from pgn.core.linalg import conjugate_gradient
from pgn.core.statistics import Direction
from pgn.estimators.critic import Critic
from pgn.estimators.step_batches import StepBatch
from pgn.experiments.trpo_recorded import (
    batch_of,
    flat,
    named,
    sb3_model,
    sb3_stages,
)
from pgn.policies.mlp import mlp
from pgn.policies.torch_policy import TorchPolicy
from pgn.steps.trust_region import TrustRegion
from pgn.tasks.gymnasium import step_sampling
from pgn.trainer.config import typed

TOLERANCE = 1e-6
BASE = ("env=gymnasium", "optimiser=natural_network", "step=trust_region")


class _Replay:
    """A stream whose every batch is the one it holds."""

    def __init__(self, batch: StepBatch):
        self.held = batch

    def batch(self, policy, params, seed, n_steps):
        return self.held


class _ReplayedCritic(Critic):
    """pgn's critic, fitting with the minibatch orders it is handed (TRPO's)."""

    orders: list | None = None

    def fit(self, obs, targets, seed, orders=None):
        return super().fit(obs, targets, seed, self.orders)


def pgn_parts(model, cfg) -> tuple[TorchPolicy, _ReplayedCritic]:
    """pgn's policy and critic with the architecture of TRPO's (weights loaded per iteration)."""
    space, obs_dim = model.action_space, int(np.prod(model.observation_space.shape))
    discrete = space.__class__.__name__ == "Discrete"
    n_actions = int(space.n) if discrete else int(space.shape[0])
    module = mlp([obs_dim, *cfg.policy.hidden, n_actions], cfg.policy.activation, 0)
    policy = TorchPolicy(module, "categorical" if discrete else "gaussian", n_actions)
    env = cfg.env
    critic = _ReplayedCritic(
        model.observation_space.shape,
        list(env.critic_hidden),
        env.critic_lr,
        env.critic_epochs,
        env.critic_minibatch,
        0,
    )
    torch.nn.utils.vector_to_parameters(flat(named(model, True)), critic.module.parameters())
    return policy, critic


def relative(ours: torch.Tensor, theirs: torch.Tensor) -> float:
    """|ours - theirs| / |theirs| (Euclidean norms; 0 where both vanish)."""
    ours, theirs = (torch.as_tensor(x, dtype=torch.float64) for x in (ours, theirs))
    size = theirs.norm().item()
    gap = (ours - theirs).norm().item()
    return 0.0 if gap == 0 else gap / size if size > 0 else float("inf")


def pgn_stages(model, cfg, policy, critic, batch, orders, record, probe) -> dict:
    """Every stage from pgn's own code on the batch, TRPO's policy weights and pgn's critic."""
    env, optimiser, step_cfg = cfg.env, typed(cfg, "optimiser"), typed(cfg, "step")
    params = record["actor"]  # the weights the batch was drawn by, in pgn's order
    sampling = step_sampling(env, _Replay(batch), policy, critic)  # env=gymnasium's own
    values = critic.values(batch.obs)
    weights = sampling.weights(batch)
    following = critic.values(batch.next_obs)
    ours = {"values": values, "bootstrap": (batch.rewards + env.gamma * following)[batch.truncated]}
    ours["advantages"] = weights["returns"] - values
    M = batch.valid.sum()
    ours["normalised"] = weights["gradient"] * M
    critic.orders = orders
    stats = sampling(params, 0)
    lam = optimiser.cg_damping if optimiser.cg_damping_scale == "absolute" else float("nan")
    fisher = stats.operator("fisher", "trpo_parity")
    ours["gradient"] = stats.gradient
    ours["fisher_b"] = fisher(record["gradient"]) + lam * record["gradient"]
    ours["fisher_probe"] = fisher(probe) + lam * probe
    solve = {
        "tolerance": optimiser.cg_tolerance,
        "max_iterations": optimiser.cg_iterations,
        "damping": optimiser.cg_damping,
        "damping_scale": optimiser.cg_damping_scale,
        "tolerance_scale": optimiser.cg_tolerance_scale,
    }
    start = record["start"] if optimiser.cg_damping_scale == "absolute" else None
    _, rule_says = conjugate_gradient(fisher, stats.gradient, start=start, **solve)
    ours["cg_iterations"] = rule_says["cg_iterations"]
    equal = {**solve, "max_iterations": record["cg_iterations"], "tolerance": 0.0}
    equal["tolerance_scale"] = "absolute"  # |r|^2 < 0 never: exactly TRPO's iterations
    ours["direction"], _ = conjugate_gradient(fisher, stats.gradient, start=start, **equal)
    noise = torch.Generator().manual_seed(0)

    def rounded(v):  # each product off by float64's rounding, 1e-15 relative
        return fisher(v) * (1 + 1e-15 * torch.randn(v.shape, generator=noise, dtype=v.dtype))

    perturbed, _ = conjugate_gradient(rounded, stats.gradient, start=start, **equal)
    ours["floor"] = torch.tensor(relative(perturbed, ours["direction"]))
    ours["own_direction"], _ = conjugate_gradient(fisher, stats.gradient, **solve)
    rule: TrustRegion = step_cfg.build(1)
    direction = Direction(ours["direction"], 0.0, "natural_cg", {})
    metric = stats.operator(rule.metric, "trpo_parity")
    first = super(TrustRegion, rule).__call__(params, direction, None, iteration=1, metric=metric)
    taken = rule(params, direction, None, iteration=1, metric=metric, stats=stats)
    ours["scale"], ours["step"] = first.size, taken.size * ours["direction"]
    ours["critic"] = flat(critic.module.parameters())
    return ours


def theirs_of(record: dict, batch: StepBatch, normalize: bool) -> dict:
    """TRPO's stages in pgn's terms (the normalised advantages by TRPO's own formula)."""
    advantages = record["advantages"]
    normalised = advantages
    if normalize:
        normalised = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
    return {
        "values": record["values"],
        "bootstrap": record["rewards"][batch.truncated],
        "advantages": advantages,
        "normalised": normalised,
        **{
            k: record[k]
            for k in (
                "gradient",
                "fisher_b",
                "fisher_probe",
                "direction",
                "scale",
                "step",
                "critic",
            )
        },
        "own_direction": record["direction"],
        "cg_iterations": record["cg_iterations"],
        "floor": torch.tensor(0.0),
    }


STAGES = (
    ("values", "values V(s_t)"),
    ("bootstrap", "bootstrap at truncation"),
    ("advantages", "GAE advantages"),
    ("normalised", "advantages, normalised"),
    ("gradient", "policy gradient"),
    ("fisher_b", "Fisher-vector product (damped), along g"),
    ("fisher_probe", "Fisher-vector product (damped), random v"),
    ("direction", "CG direction (TRPO's x_0)"),
    ("scale", "step scale"),
    ("step", "accepted step"),
    ("critic", "critic after its update"),
)


# not stages: rows that say how far pgn's own stopping rule and start take it from TRPO's
INFORMATIVE = (
    ("cg_iterations", "CG iterations, pgn's stopping rule from TRPO's x_0"),
    ("own_direction", "pgn's own CG direction (x_0 = 0)"),
    ("floor", "CG's rounding floor: its direction's change under products off by 1e-15"),
)


def compare(env_id: str, overrides: list[str], iterations: int, seed: int) -> list[dict]:
    """Each iteration's rows: stage, relative difference, within TOLERANCE; the last row per
    iteration is pgn's own direction (from x_0 = 0), informative."""
    from pgn.trainer.cli import compose

    cfg = compose(*BASE, f"env.id={env_id}", *overrides)
    torch.manual_seed(seed)  # TRPO's sampling reads the global RNG, as sb3-contrib's always does
    model, venv = sb3_model(env_id, cfg, seed)
    policy, critic = pgn_parts(model, cfg)
    _, callback = model._setup_learn(iterations * model.n_steps * model.n_envs, None)
    rows = []
    for k in range(iterations):
        model.collect_rollouts(model.env, callback, model.rollout_buffer, model.n_steps)
        batch = batch_of(model, venv.steps)
        probe = torch.randn(
            len(flat(named(model, False))),
            dtype=torch.float64,
            generator=torch.Generator().manual_seed(seed + k),
        )
        record, orders = sb3_stages(model, seed + k, probe)
        ours = pgn_stages(model, cfg, policy, critic, batch, orders, record, probe)
        theirs = theirs_of(record, batch, model.normalize_advantage)
        for key, label in STAGES:
            size = torch.as_tensor(theirs[key]).numel()
            gap = relative(ours[key], theirs[key]) if size else 0.0
            rows.append(
                {
                    "iteration": k + 1,
                    "stage": label,
                    "relative": gap,
                    "ok": gap <= TOLERANCE,
                    "size": size,
                }
            )
        for key, label in INFORMATIVE:
            gap = ours["floor"].item() if key == "floor" else relative(ours[key], theirs[key])
            row = {"iteration": k + 1, "stage": label, "relative": gap, "ok": None, "size": 1}
            rows.append(row)
    venv.close()
    return rows


def table(rows: list[dict]) -> str:
    """One iteration's stage a row: its relative difference and whether it is within TOLERANCE."""
    lines = [
        f"| iteration | stage | relative difference | within {TOLERANCE:g} |",
        "|---|---|---|---|",
    ]
    for row in rows:
        verdict = "-" if row["ok"] is None else "yes" if row["ok"] else "**no**"
        lines.append(f"| {row['iteration']} | {row['stage']} | {row['relative']:.2e} | {verdict} |")
    return "\n".join(lines)


def report(results: dict[str, list[dict]], command: str) -> str:
    """Each stage's largest relative difference over the iterations, an environment a column."""
    envs = list(results)
    lines = [
        "# pgn's natural gradient and trust region against sb3-contrib's TRPO, stage by stage",
        "",
        f"Written by `{command}` (pgn.experiments.trpo_parity; docs/trpo-parity.md).",
        "Each cell is the largest relative difference |pgn - TRPO| / |TRPO| over the iterations,",
        f"on the same batches and weights; every stage must be within {TOLERANCE:g}. The last",
        "three rows are informative: the CG iterations pgn's own stopping rule takes (relative to",
        "TRPO's), pgn's own CG direction, started at 0 where TRPO starts at 1e-4 N(0, I), and",
        "CG's rounding floor: how far its direction moves when every product is off by 1e-15.",
        "",
        "| stage | " + " | ".join(envs) + " |",
        "|---|" + "---|" * len(envs),
    ]
    for stage in dict.fromkeys(row["stage"] for row in next(iter(results.values()))):
        cells = [max(r["relative"] for r in results[e] if r["stage"] == stage) for e in envs]
        lines.append(f"| {stage} | " + " | ".join(f"{c:.1e}" for c in cells) + " |")
    checked = [row for rows in results.values() for row in rows if row["ok"] is not None]
    beyond = sum(not row["ok"] for row in checked)
    lines += ["", f"{beyond} of {len(checked)} stage comparisons beyond {TOLERANCE:g}.", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m pgn.experiments.trpo_parity", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--env", nargs="+", required=True, help="Gymnasium ids (Box obs.)")
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", help="write the report (each stage's largest difference) here")
    parser.add_argument("overrides", nargs="*", help="pgn config overrides (key=value)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    results = {}
    for env_id in args.env:
        results[env_id] = compare(env_id, args.overrides, args.iterations, args.seed)
        print(f"{env_id}\n{table(results[env_id])}\n")
    command = " ".join(["python -m pgn.experiments.trpo_parity", *(argv or sys.argv[1:])])
    text = report(results, command)
    print(text.splitlines()[-1])
    if args.out:
        Path(args.out).write_text(text)
    return 1 if any(row["ok"] is False for rows in results.values() for row in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
