"""pgn against its peers on Gymnasium environments (issues 10 and 23): pgn's directions, each as
`pgn env=gymnasium` runs, beside sb3-contrib's TRPO and Stable-Baselines3's PPO at their
documented default hyperparameters, at one budget of environment steps, on shared seeds.

    python -m pgn.experiments.compare [--scale small|full] [--envs ...] [--seeds N]
        [--first-seed S] [--budget STEPS] [--methods ...] [--jobs 2] [--out runs/compare]
        [--publish DIR] [--plan docs/preregistration/gymnasium.yaml]

The default methods (DEFAULT) are approximate Newton (Gauss-Newton part of H2), natural gradient
and steepest ascent on env=gymnasium's one estimate (the actor-critic estimator on batches of
steps, conf/env/gymnasium.yaml) and its trust-region step, so that they differ only in their
curvature, and TRPO and PPO. Scales (SCALES): small is 10 seeds x 100,000 steps on CartPole-v1,
Acrobot-v1, Pendulum-v1 and InvertedPendulum-v5; full adds Hopper-v5 at 1,000,000 steps on 5
seeds. With --plan, the report adds the first block's pre-registered section (planned()): the
targets, the overall test and rliable's aggregates (pgn.experiments.aggregate), or a family of
paired t tests on one environment (pgn.experiments.paired_family).

The other PGN entries are earlier configurations, kept so that their reports can be rerun: the
paper's episodic estimator (whole episodes, reward-to-go weights) with a KL radius (MAX_KL of
the discounted per-episode KL, chosen in issue 10 from {0.01, 0.1, 1} on seed 1000), with the
mean baseline or rewards shifted to >= 0 (`env.reward_offset` = FLOORS), and actor-critic
variants (full curvature, orthogonal initialisation, whole episodes in a batch, episodes that
continue across batches). "<method>, max_kl <value>" runs a pgn method at step.max_kl = value
(pgn.experiments.max_kl).

Budget: a pgn run ends at the first iteration past it (`samples_budget`); PPO and TRPO learn for
`total_timesteps` in whole rollouts of 2,048 steps. Final return, the same for every method: the
mean undiscounted return of `--episodes` fresh episodes of the stochastic policy, reset from
seeds shared by all methods. Learning curve: the undiscounted returns of the training episodes
against the environment steps taken when they ended; its means over the budget's fourth fifth
and over the rest, and their difference, say whether a run was still learning when the budget
ran out (pgn.experiments.learning_at_budget). Seconds: the wall time of training alone, one run
a core (`--jobs` at once), per 100,000 steps. Comparison: per environment, the
reference against each other method, paired on seeds (pgn.experiments.paired: sign test and
Wilcoxon on the differences of final return, Holm across the methods; the verdict rule is
pgn.experiments.paired's).
Every run has its own directory and a finished run is never re-run, so a killed comparison
resumes where it was. --publish DIR copies the report and its figures to DIR and the rows it
read (one a run) to DIR/data/NAME.jsonl, from which the tests regenerate its tables.

PPO and TRPO need stable-baselines3 and sb3-contrib, which `make compare` installs in its own
virtual environment (they are not pgn dependencies).
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import re
import shlex
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
import torch

from pgn.core.seeds import SeedPlan, generator
from pgn.core.standard_error import mean_and_stderr
from pgn.envs.gymnasium_env import GymnasiumVector
from pgn.experiments import paired_family, zoo
from pgn.experiments.compare_tables import report
from pgn.experiments.evaluation import episode_returns
from pgn.experiments.learning_at_budget import late_returns
from pgn.experiments.peers import peer_names, peer_run, trained_by
from pgn.experiments.run_diagnostics import diagnostics
from pgn.experiments.runs import copy_out
from pgn.experiments.wall_clock import WallClock

ENVS = ("CartPole-v1", "Acrobot-v1", "Pendulum-v1", "InvertedPendulum-v5")
# each scale: blocks of (environments, seeds, budget), run and reported one after the other
SCALES = {
    "small": [(ENVS, 10, 100_000)],
    "full": [(ENVS, 10, 100_000), (("Hopper-v5",), 5, 1_000_000)],
}
MAX_KL = 0.01
# minus the smallest reward a step can pay: Acrobot's -1; Pendulum's -(pi^2 + 0.1 * 8^2 + 0.001
# * 2^2) at the largest angle, speed and torque (CartPole's rewards are >= 0 already)
FLOORS = {"Acrobot-v1": 1.0, "Pendulum-v1": math.pi**2 + 0.1 * 8**2 + 0.001 * 2**2}
SOLVER = ["optimiser.cg_iterations=15", "optimiser.cg_damping=0.1"]
# the episodic estimator (whole episodes, reward-to-go weights) under a KL radius: issue 10's
EPISODIC = ["env.rollout=episodes", "env.critic=none", "step=kl_radius", f"step.max_kl={MAX_KL}",
            "step.kl=fisher",
            "env.num_envs=16"]  # fmt: skip
PGN = {
    "approximate_newton_cg": [*EPISODIC, "optimiser=approximate_newton_cg", *SOLVER],
    "approximate_newton_cg, mean baseline": [
        *EPISODIC, "optimiser=approximate_newton_cg", *SOLVER, "env.baseline=mean"
    ],
    "approximate_newton_cg, rewards >= 0": [*EPISODIC, "optimiser=approximate_newton_cg", *SOLVER],
    "natural_cg": [*EPISODIC, "optimiser=natural_cg", *SOLVER],
    "steepest": [*EPISODIC, "optimiser=steepest"],
    # env=gymnasium's own configuration (conf/env/gymnasium.yaml: the actor-critic estimator on
    # batches of steps, TRPO's step), the directions differing only in curvature (issue 23)
    "approximate_newton, actor-critic": [
        "optimiser=approximate_newton_network", "optimiser.curvature=full"
    ],
    "approximate_newton, actor-critic, Gauss-Newton": [
        "optimiser=approximate_newton_network", "optimiser.curvature=gauss_newton"
    ],
    "approximate_newton, actor-critic, Gauss-Newton, orthogonal init": [
        "optimiser=approximate_newton_network", "optimiser.curvature=gauss_newton",
        "policy.init=orthogonal",
    ],
    # the same batch of 2,048 steps from 2 sub-environments of 1,024: an episode of up to 1,000
    # steps (Hopper-v5's) fits inside a batch, which restarts its episodes (step_batches.collect)
    "approximate_newton, actor-critic, Gauss-Newton, 2 x 1024 steps": [
        "optimiser=approximate_newton_network", "optimiser.curvature=gauss_newton",
        "env.num_envs=2", "env.n_steps=1024",
    ],
    # episodes going on across batches, as SB3's do (pgn.estimators.episode_stream)
    "approximate_newton, actor-critic, Gauss-Newton, episodes continue": [
        "optimiser=approximate_newton_network", "optimiser.curvature=gauss_newton",
        "env.episodes=continue",
    ],
    "natural, actor-critic": ["optimiser=natural_network"],
    "steepest, actor-critic": ["optimiser=steepest"],
}  # fmt: skip
PEERS = peer_names()  # TRPO and PPO at their defaults, and at their zoo presets
REFERENCE = "approximate_newton, actor-critic, Gauss-Newton"  # env=gymnasium's default
# make compare's methods: the three directions on env=gymnasium's one estimate, and the peers
DEFAULT = [REFERENCE, "natural, actor-critic", "steepest, actor-critic", "TRPO", "PPO"]
SHIFTED = "approximate_newton_cg, rewards >= 0"  # its offset is the environment's FLOORS entry
VARIANT = ", max_kl "  # "<method>, max_kl <value>": a pgn method with step.max_kl=<value>
# env.final_episodes: the fewest, since a pgn run's own final evaluation is not the comparison's
# (run_one evaluates every method alike on shared resets); 64 would add 2 to 5 s a run
COMMON = ["env=gymnasium", "env.final_episodes=2",
          "iterations=100000", "tensorboard=false", "progress=false", "threads=1"]  # fmt: skip


# pgn's directions on the zoo's tuned TRPO preset of the environment (pgn.experiments.zoo)
ZOO_PGN = {
    "natural, zoo TRPO preset": ["optimiser=natural_network"],
    "approximate_newton, zoo TRPO preset": ["optimiser=approximate_newton_network"],
}


def pgn_overrides(method: str, env_id: str | None = None) -> list[str] | None:
    """The pgn overrides of a method (its PGN entry, and step.max_kl for a "<method>, max_kl
    <value>" variant; a ZOO_PGN method's with env_id's TRPO preset), or None for a peer or an
    unknown name."""
    base, _, max_kl = method.partition(VARIANT)
    if base in ZOO_PGN:
        preset = [] if env_id is None else zoo.pgn_overrides(zoo.preset("trpo", env_id))
        return [*ZOO_PGN[base], *preset]
    if base not in PGN:
        return None
    return [*PGN[base], *([f"step.max_kl={float(max_kl)!r}"] if max_kl else [])]


def methods_for(env_id: str, methods) -> list[str]:
    """The methods that run on env_id: the shifted-rewards variant only where rewards can be
    negative (elsewhere it is the plain run)."""
    return [m for m in methods if m != SHIFTED or env_id in FLOORS]


def pgn_run(env_id: str, method: str, seed: int, budget: int, run_dir: Path) -> dict:
    """A pgn run (resumed if it was killed): {steps, seconds, curve}, curve [(steps, return)]
    one point an iteration (the mean return of its episodes, at the steps drawn by its end)."""
    if not (run_dir / "summary.json").exists():
        offset = [f"env.reward_offset={FLOORS[env_id]!r}"] if method == SHIFTED else []
        overrides = [*COMMON, *pgn_overrides(method, env_id), *offset, f"env.id={env_id}",
                     f"seeds.master={seed}", f"samples_budget={budget}", "resume=true",
                     f"hydra.run.dir={run_dir}"]  # fmt: skip
        done = subprocess.run([sys.executable, "-m", "pgn", *overrides])
        if done.returncode != 0:
            raise SystemExit(f"compare: the pgn run failed: pgn {' '.join(overrides)}")
    summary = json.loads((run_dir / "summary.json").read_text())
    rows = [json.loads(line) for line in (run_dir / "history.jsonl").read_text().splitlines()]
    curve = [(r["samples/total"], r["estimator/return"]) for r in rows if "estimator/return" in r]
    return {"steps": summary["samples"], "seconds": summary["seconds"], "curve": curve}


def pgn_actor(run_dir: Path, seed: int):
    """The final policy of a pgn run as observations -> sampled actions, reading them through
    the normalisation moments its checkpoint holds (frozen), if any."""
    from omegaconf import OmegaConf

    from pgn.tasks.gymnasium import frozen_observations, network_policy
    from pgn.trainer.checkpoint import load_checkpoint

    cfg = OmegaConf.load(run_dir / "config.yaml")
    vector = GymnasiumVector(cfg.env.id, 2, "sync")
    policy = network_policy(vector, cfg.policy, 0)
    vector.close()
    params = torch.tensor(json.loads((run_dir / "summary.json").read_text())["params"])
    reads = frozen_observations(cfg.env, load_checkpoint(run_dir / "checkpoint.pt").get("task"))
    sampler = generator(seed)
    return lambda observation: policy.sample(params.to(torch.float64), reads(observation), sampler)


def directory_name(method: str) -> str:
    """A method's label as a directory name: runs of letters, digits, '.' and '-' joined by '_'
    (Hydra's override grammar takes no '>' or '=' in hydra.run.dir)."""
    return "_".join(re.findall(r"[A-Za-z0-9.-]+", method.replace("_", " ")))


def run_one(env_id: str, method: str, seed: int, budget: int, episodes: int, out: Path) -> dict:
    """One (environment, method, seed): trained (or resumed), evaluated; its results row. Its
    curve goes to the run's own directory (curve.json), not into the row."""
    torch.set_num_threads(1)
    run_dir = out / env_id / directory_name(method) / str(seed)
    evaluation = int(SeedPlan(0, seed + 1, 1).per_experiment("evaluation")[seed])
    if pgn_overrides(method) is not None:
        facts = pgn_run(env_id, method, seed, budget, run_dir)
        act = pgn_actor(run_dir, evaluation)
    else:
        act, facts = peer_run(method, env_id, seed, budget, run_dir)
    (run_dir / "curve.json").write_text(json.dumps(facts["curve"]))
    values = episode_returns(act, env_id, evaluation, episodes)
    row = {"env": env_id, "method": method, "seed": seed, "steps": int(facts["steps"]),
           "seconds": float(facts["seconds"]), "return": mean_and_stderr(values)[0],
           "stderr": mean_and_stderr(values)[1], **trained_by(run_dir, facts)}  # fmt: skip
    row.update({key: value for key, fill in _fills(budget).items()
                if (value := fill(row, run_dir)) is not None})  # fmt: skip
    return row


def _fills(budget: int) -> dict:
    """The fields of a row computed from its run's directory, key -> (row, run_dir) -> value
    (None where the run's files do not give it): a pgn run's step diagnostics, and every run's
    late training returns (pgn.experiments.learning_at_budget)."""

    def steps(row, run_dir):
        pgn = pgn_overrides(row["method"]) is not None
        return diagnostics(run_dir) if pgn and (run_dir / "history.jsonl").exists() else None

    def late(row, run_dir):
        curve = run_dir / "curve.json"
        return late_returns(json.loads(curve.read_text()), budget) if curve.exists() else None

    return {"diagnostics": steps, "late": late}


def backfill(done: dict, out: Path, results_file: Path, budget: int) -> None:
    """Rows written before rows held a field of _fills get it from their run directories
    (out/env/directory_name(method)/seed), where those are still there; results.jsonl is
    rewritten atomically."""
    found = 0
    for row in done.values():
        run_dir = out / row["env"] / directory_name(row["method"]) / str(row["seed"])
        for key, fill in _fills(budget).items():
            if key not in row and (value := fill(row, run_dir)) is not None:
                row[key], found = value, found + 1
    if found:
        temporary = results_file.with_name(results_file.name + ".tmp")
        temporary.write_text("".join(json.dumps(done[key]) + "\n" for key in sorted(done)))
        temporary.replace(results_file)


def run(envs, seeds, budget: int, methods, episodes: int, out: Path, jobs: int = 1,
        kept=lambda row: None):  # fmt: skip
    """Every (environment, method, seed in seeds), evaluated, `jobs` at a time (processes of one
    thread each); results.jsonl keeps each row as it comes, and a row there is never run again;
    kept(row) is called after each is written. Returns the rows asked for (results.jsonl may
    hold others)."""
    out.mkdir(parents=True, exist_ok=True)
    results_file = out / "results.jsonl"
    done = {}
    if results_file.exists():
        for line in results_file.read_text().splitlines():
            row = json.loads(line)
            done[(row["env"], row["method"], row["seed"])] = row
    asked = [(env_id, method, seed) for env_id in envs for seed in seeds
             for method in methods_for(env_id, methods)]  # fmt: skip
    pending = [key for key in asked if key not in done]

    def keep(row):
        with results_file.open("a") as handle:
            handle.write(json.dumps(row) + "\n")
        done[(row["env"], row["method"], row["seed"])] = row
        kept(row)

    failed = []
    if jobs == 1:
        for key in pending:
            try:
                keep(run_one(*key, budget, episodes, out))
            except (Exception, SystemExit) as error:  # the others still run; named below
                failed.append(f"{key}: {error}")
    else:  # spawned, not forked: the parent's torch threads must not be copied mid-state
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(jobs, mp_context=context) as pool:
            futures = {pool.submit(run_one, *key, budget, episodes, out): key for key in pending}
            for future in as_completed(futures):
                try:
                    keep(future.result())
                except (Exception, SystemExit) as error:
                    failed.append(f"{futures[future]}: {error}")
    if failed:
        raise SystemExit(f"compare: {len(failed)} runs failed: " + "; ".join(failed))
    backfill(done, out, results_file, budget)
    return [done[key] for key in sorted(asked)]  # what was asked: a report of just those


def smoothed(curve, grid: np.ndarray, window: float) -> np.ndarray:
    """A run's learning curve on `grid` (steps): at each point, the mean return of the training
    episodes that ended in the last `window` steps (the last value before, where none did)."""
    steps = np.array([s for s, _ in curve], dtype=float)
    returns = np.array([r for _, r in curve], dtype=float)
    values, last = np.full(len(grid), np.nan), np.nan
    for i, x in enumerate(grid):
        inside = (steps > x - window) & (steps <= x)
        last = returns[inside].mean() if inside.any() else last
        values[i] = last
    return values


def _band(curves: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard error over the runs (rows) of curves (runs, points), each point over
    the runs that have a value there (NaN where none has; s.e. 0 where one has)."""
    finite = np.isfinite(curves)
    count = finite.sum(0)
    total = np.where(finite, curves, 0.0).sum(0)
    mean = np.divide(total, count, out=np.full(count.shape, np.nan), where=count > 0)
    squares = np.where(finite, (curves - mean) ** 2, 0.0).sum(0)
    variance = np.divide(squares, count - 1, out=np.zeros(count.shape), where=count > 1)
    return mean, np.sqrt(variance / np.maximum(count, 1))


def figure(results: list[dict], out: Path, budget: int, path: Path) -> None:
    """Return against environment steps: per environment and method, the mean over seeds of
    each seed's smoothed curve (window budget / 10), with a band of ± one standard error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    envs = sorted({r["env"] for r in results})
    order = sorted({r["method"] for r in results}, key=lambda m: (m != REFERENCE, m))
    colours = {method: f"C{i}" for i, method in enumerate(order)}  # one colour a method
    grid = np.linspace(budget / 20, budget, 40)
    fig, axes = plt.subplots(1, len(envs), figsize=(5 * len(envs), 4), squeeze=False)
    for ax, env_id in zip(axes[0], envs, strict=True):
        rows = [r for r in results if r["env"] == env_id]
        for method in sorted({r["method"] for r in rows}, key=lambda m: (m != REFERENCE, m)):
            curves = []
            for r in rows:
                if r["method"] != method:
                    continue
                run_dir = out / env_id / directory_name(method) / str(r["seed"])
                curve = json.loads((run_dir / "curve.json").read_text())
                curves.append(smoothed(curve, grid, budget / 10))
            mean, spread = _band(np.array(curves))
            ax.plot(grid, mean, label=method, color=colours[method])
            ax.fill_between(grid, mean - spread, mean + spread, alpha=0.2, color=colours[method])
        ax.set(title=env_id, xlabel="environment steps", ylabel="training episodes' return")
    handles = {h.get_label(): h for ax in axes[0] for h in ax.get_lines()}
    inches = 0.042 * max(map(len, order)) + 0.4  # a label's width at fontsize 7, its line too
    columns = max(1, min(len(order), int(5 * len(envs) / inches)))  # beneath 5-inch panels
    fig.legend([handles[m] for m in order], order, loc="lower center", ncol=columns,
               fontsize=7)  # fmt: skip
    fig.tight_layout(rect=(0, 0.08 * math.ceil(len(order) / columns), 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def blocks(args) -> list[tuple]:
    """The (environments, seeds, budget) blocks to run: the scale's, or one block of the
    --envs, --seeds (counted from --first-seed) and --budget given, the scale's first block
    filling what is not given."""
    scale = SCALES[args.scale]
    if args.envs is None and args.seeds is None and args.budget is None:
        return [(envs, range(args.first_seed, args.first_seed + n), b) for envs, n, b in scale]
    envs, n, budget = scale[0]
    n = args.seeds or n
    return [(args.envs or envs, range(args.first_seed, args.first_seed + n), args.budget or budget)]


def load_plan(path: Path) -> dict:
    """A pre-registration, checked by the module that reports it: a family of paired t tests on
    one environment (pgn.experiments.paired_family, a plan that names `pairs`) or make compare's
    targets and aggregates (pgn.experiments.aggregate). Read before any run, so that a plan the
    report cannot use stops the comparison at its start, not after hours of runs."""
    if paired_family.is_plan(path):
        return paired_family.load_plan(path)
    from pgn.experiments import aggregate

    return aggregate.load_plan(path)


def planned(plan: dict, results: list[dict], profiles: Path) -> tuple[str, list[Path]]:
    """The pre-registered section of the report and the figures it drew (load_plan's two
    kinds; aggregate draws the performance profiles to `profiles`)."""
    if "pairs" in plan:
        return paired_family.report(results, plan), []
    from pgn.experiments import aggregate

    return aggregate.report(results, plan, profiles), [profiles]


def arguments() -> argparse.ArgumentParser:
    """The command line (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", choices=sorted(SCALES), default="small")
    parser.add_argument("--envs", nargs="+", help="default: the scale's")
    parser.add_argument("--seeds", type=int, help="how many seeds; default: the scale's")
    parser.add_argument("--first-seed", type=int, default=0, help="the first seed (seeds.master)")
    parser.add_argument("--budget", type=int, help="environment steps a run; default: the scale's")
    parser.add_argument("--episodes", type=int, default=32)
    parser.add_argument("--methods", nargs="+", default=DEFAULT)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("runs/compare"))
    parser.add_argument("--publish", type=Path, help="also copy the report and figures here, "
                        "and the rows it read to DIR/data/NAME.jsonl")  # fmt: skip
    parser.add_argument("--reference", default=REFERENCE, help="the method paired with the others")
    parser.add_argument("--title", default="pgn against TRPO and PPO on Gymnasium")
    parser.add_argument("--holm", choices=("methods", "environments"), default="methods",
                        help="the family of the Holm correction")  # fmt: skip
    parser.add_argument("--name", default="gymnasium", help="the report's file name, NAME.md")
    parser.add_argument("--plan", type=Path, help="a pre-registration whose tests the report "
                        "adds (planned())")  # fmt: skip
    return parser


def main(argv: list[str] | None = None) -> None:
    args = arguments().parse_args(argv)
    unknown = [m for m in args.methods if pgn_overrides(m) is None and m not in PEERS]
    if unknown:
        raise SystemExit(f"compare: unknown methods {unknown}; known: {[*PGN, *PEERS]}")
    if args.jobs < 1:
        raise SystemExit(f"compare: --jobs must be >= 1, got {args.jobs}")
    plan = None if args.plan is None else load_plan(args.plan)
    clock = WallClock(args.out / "wall_seconds.json")
    sections, written, data = [], [], []
    try:
        for i, (envs, seeds, budget) in enumerate(blocks(args)):
            results = run(envs, seeds, budget, args.methods, args.episodes, args.out, args.jobs,
                          kept=lambda row: clock.write())  # fmt: skip
            name = args.name if i == 0 else f"{args.name}-{budget // 1000}k"
            rows_file = args.out / "data" / f"{name}.jsonl"  # what the report reads, to commit
            rows_file.parent.mkdir(exist_ok=True)
            rows_file.write_text("".join(json.dumps(row) + "\n" for row in results))
            data.append(rows_file)
            figure(results, args.out, budget, args.out / f"{name}.png")
            written.append(args.out / f"{name}.png")
            sections.append(f"Return against steps: [{name}.png]({name}.png).\n\n"
                            + report(results, budget, args.reference, args.holm))  # fmt: skip
            if plan is not None and i == 0:
                section, figures = planned(plan, results, args.out / f"{name}-profiles.png")
                sections.append(section)
                written += figures
    finally:  # a failed or interrupted invocation keeps the time it spent
        wall = clock.write()
    command = " ".join(shlex.quote(a) for a in (sys.argv[1:] if argv is None else argv))
    text = (
        f"# {args.title}\n\n"
        f"`python -m pgn.experiments.compare {command}`: {wall / 60:,.0f} minutes of wall time "
        f"on this machine, summed over the invocations that ran it (a killed comparison "
        f"resumes).\n\n" + "\n".join(sections)
    )
    (args.out / f"{args.name}.md").write_text(text)
    copy_out([args.out / f"{args.name}.md", *written], args.publish)
    copy_out(data, args.publish and args.publish / "data")
    print(text)


if __name__ == "__main__":
    main()
