"""pgn against its peers on Gymnasium environments (issue 10): approximate Newton and natural
gradient by conjugate gradients and steepest ascent, each as `pgn env=gymnasium` runs, beside
sb3-contrib's TRPO and Stable-Baselines3's PPO at their documented default hyperparameters, at
one budget of environment steps, on shared seeds.

    python -m pgn.experiments.compare [--envs CartPole-v1 Acrobot-v1 Pendulum-v1] [--seeds 5]
        [--budget 100000] [--methods ...] [--out runs/compare]      (`make compare`)

Budget: every environment step a method takes counts, pgn's step-set scores included
(`samples_budget`, whose run ends at the first iteration past it; PPO and TRPO learn for
`total_timesteps`). Evaluation, the same for every method: the mean undiscounted return of
`--episodes` fresh episodes of the stochastic policy, reset from seeds shared by all methods.
Comparison: per environment, approximate Newton (CG) against each other method, paired on
seeds (pgn.paired: sign test and Wilcoxon on the differences of final return, Holm across the
methods; the verdict rule is pgn.paired's). Every run has its own directory and is not re-run
once it has a result, so a killed comparison resumes.

PPO and TRPO need stable-baselines3 and sb3-contrib, which `make compare` installs in its own
virtual environment (they are not pgn dependencies).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import torch

from pgn.envs.gymnasium_env import GymnasiumVector
from pgn.paired import holm, median_interval, sign_test, verdict, wilcoxon
from pgn.seeds import SeedPlan, generator

ENVS = ("CartPole-v1", "Acrobot-v1", "Pendulum-v1")
# pgn's methods: the trainer's overrides (the network is policy=mlp's default 64 x 64 tanh, as
# Stable-Baselines3's MlpPolicy; 10 CG products a direction, as TRPO's solver)
PGN = {
    "approximate_newton_cg": ["optimiser=approximate_newton_cg", "optimiser.cg_iterations=10"],
    "approximate_newton_cg, mean baseline": [
        "optimiser=approximate_newton_cg", "optimiser.cg_iterations=10", "env.baseline=mean"
    ],
    "natural_cg": ["optimiser=natural_cg", "optimiser.cg_iterations=10"],
    "steepest": ["optimiser=steepest"],
}  # fmt: skip
COMMON = ["env=gymnasium", "step=step_set", "step.candidates=[0.25,1,4]", "env.num_envs=16",
          "env.evaluation_episodes=8", "iterations=100000", "tensorboard=false",
          "progress=false"]  # fmt: skip
PEERS = ("TRPO", "PPO")
REFERENCE = "approximate_newton_cg"


def episode_returns(act, env_id: str, seed: int, episodes: int, max_steps: int = 10_000):
    """Undiscounted returns (episodes,) of `act` (observations (N, ...) -> actions) on fresh
    episodes whose resets come from `seed`: the same episodes' starts for every method."""
    vector = GymnasiumVector(env_id, episodes, "sync")
    observation = vector.reset(np.random.SeedSequence(seed).generate_state(episodes).tolist())
    alive, total = (
        torch.ones(episodes, dtype=torch.bool),
        torch.zeros(episodes, dtype=torch.float64),
    )
    for _ in range(max_steps):
        observation, reward, ended = vector.step(act(observation))
        total += torch.where(alive, reward, 0.0)
        alive &= ~ended
        if not alive.any():
            break
    vector.close()
    return total.numpy()


def pgn_run(env_id: str, method: str, seed: int, budget: int, run_dir: Path) -> dict:
    """A pgn run (resumed if it was killed) and its final policy's parameters."""
    if not (run_dir / "summary.json").exists():
        overrides = [*COMMON, *PGN[method], f"env.id={env_id}", f"seeds.master={seed}",
                     f"samples_budget={budget}", "resume=true",
                     f"hydra.run.dir={run_dir}"]  # fmt: skip
        done = subprocess.run([sys.executable, "-m", "pgn", *overrides])
        if done.returncode != 0:
            raise SystemExit(f"compare: the pgn run failed: pgn {' '.join(overrides)}")
    return json.loads((run_dir / "summary.json").read_text())


def pgn_actor(run_dir: Path, seed: int):
    """The final policy of a pgn run as observations -> sampled actions."""
    from omegaconf import OmegaConf

    from pgn.tasks.gymnasium import network_policy

    cfg = OmegaConf.load(run_dir / "config.yaml")
    vector = GymnasiumVector(cfg.env.id, 2, "sync")
    policy = network_policy(vector, cfg.policy, 0)
    vector.close()
    params = torch.tensor(json.loads((run_dir / "summary.json").read_text())["params"])
    sampler = generator(seed)
    return lambda observation: policy.sample(params.to(torch.float64), observation, sampler)


def peer_actor(name: str, env_id: str, seed: int, budget: int, run_dir: Path):
    """TRPO or PPO at its defaults, trained for `budget` steps (saved, so not re-trained), as
    (observations -> sampled actions, the steps it took: whole rollouts of n_steps)."""
    try:
        from sb3_contrib import TRPO
        from stable_baselines3 import PPO
    except ImportError:
        raise SystemExit(
            "compare: TRPO and PPO need stable-baselines3 and sb3-contrib: run `make compare`, "
            "which installs them in .venv-compare, or pass --methods without them"
        ) from None
    algorithm = {"TRPO": TRPO, "PPO": PPO}[name]
    saved = run_dir / "model.zip"
    if saved.exists():
        model = algorithm.load(saved, device="cpu")
    else:
        run_dir.mkdir(parents=True, exist_ok=True)
        model = algorithm("MlpPolicy", env_id, seed=seed, device="cpu", verbose=0)
        model.learn(total_timesteps=budget)
        model.save(saved)

    def act(observation):
        actions, _ = model.predict(observation.numpy().astype(np.float32), deterministic=False)
        return torch.as_tensor(actions)

    return act, int(model.num_timesteps)


def run(envs, seeds: int, budget: int, methods, episodes: int, out: Path) -> list[dict]:
    """Every (environment, method, seed), evaluated; results.jsonl keeps them as they come."""
    out.mkdir(parents=True, exist_ok=True)
    results_file = out / "results.jsonl"
    done = {}
    if results_file.exists():
        for line in results_file.read_text().splitlines():
            row = json.loads(line)
            done[(row["env"], row["method"], row["seed"])] = row
    evaluation = SeedPlan(0, seeds, 1).per_experiment("evaluation")
    for env_id in envs:
        for seed in range(seeds):
            for method in methods:
                if (env_id, method, seed) in done:
                    continue
                run_dir = out / env_id / method.replace(", ", "_").replace(" ", "_") / str(seed)
                if method in PGN:
                    summary = pgn_run(env_id, method, seed, budget, run_dir)
                    act, steps = pgn_actor(run_dir, int(evaluation[seed])), summary["samples"]
                else:
                    act, steps = peer_actor(method, env_id, seed, budget, run_dir)
                values = episode_returns(act, env_id, int(evaluation[seed]), episodes)
                stderr = values.std(ddof=1) / len(values) ** 0.5
                row = {"env": env_id, "method": method, "seed": seed, "steps": int(steps),
                       "return": float(values.mean()), "stderr": float(stderr)}  # fmt: skip
                with results_file.open("a") as handle:
                    handle.write(json.dumps(row) + "\n")
                done[(env_id, method, seed)] = row
    return list(done.values())


def report(results: list[dict], budget: int) -> str:
    """Per environment: each method's final return (mean over seeds and its spread), and
    approximate Newton (CG) against each other method paired on seeds."""
    lines = [
        f"Budget {budget:,} environment steps a run; final return = mean undiscounted return of "
        "fresh episodes of the stochastic policy, shared resets.",
        "",
        "| environment | method | seeds | final return (mean) | min .. max | steps used (mean) |",
        "|---|---|---|---|---|---|",
    ]
    comparisons = []
    for env_id in sorted({r["env"] for r in results}):
        rows = [r for r in results if r["env"] == env_id]
        methods = sorted({r["method"] for r in rows}, key=lambda m: (m != REFERENCE, m))
        by = {m: {r["seed"]: r for r in rows if r["method"] == m} for m in methods}
        for method in methods:
            values = [r["return"] for r in by[method].values()]
            steps = np.mean([r["steps"] for r in by[method].values()])
            lines.append(
                f"| {env_id} | {method} | {len(values)} | {np.mean(values):.1f} "
                f"| {min(values):.1f} .. {max(values):.1f} | {steps:,.0f} |"
            )
        tests = []
        for method in methods:
            if method == REFERENCE or REFERENCE not in by:
                continue
            shared = sorted(set(by[REFERENCE]) & set(by[method]))
            if not shared:
                continue
            ours = np.array([by[REFERENCE][s]["return"] for s in shared])
            theirs = np.array([by[method][s]["return"] for s in shared])
            # pgn.paired's tests count "smaller is better": returns are compared negated
            tests.append(
                (method, ours - theirs, sign_test(-ours, -theirs), wilcoxon(-ours, -theirs))
            )
        adjusted = holm([t[2].p for t in tests]) if tests else []
        for (method, differences, sign, (_, wilcoxon_p)), p in zip(tests, adjusted, strict=True):
            interval = median_interval(differences)
            comparisons.append(
                f"| {env_id} | {REFERENCE} - {method} | {len(differences)} "
                f"| {interval.median:+.1f} [{interval.low:+.1f}, {interval.high:+.1f}] "
                f"| {sign.wins}-{sign.losses} | {sign.p:.3g} | {wilcoxon_p:.3g} | {p:.3g} "
                f"| {verdict(sign, p)} |"
            )
    if comparisons:
        lines += [
            "",
            "Paired on seeds: the median difference of final return with its distribution-free "
            "95% interval (infinite below 6 seeds), wins-losses, the sign test, Wilcoxon, Holm "
            "across the methods of an environment; verdict on 'approximate Newton (CG) returns "
            "more' (pgn.paired).",
            "",
            "| environment | paired difference | seeds | median [95% interval] | wins-losses "
            "| sign test p | Wilcoxon p | Holm p (sign) | verdict |",
            "|---|---|---|---|---|---|---|---|---|",
            *comparisons,
        ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=list(ENVS))
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--budget", type=int, default=100_000)
    parser.add_argument("--episodes", type=int, default=32)
    parser.add_argument("--methods", nargs="+", default=[*PGN, *PEERS])
    parser.add_argument("--out", type=Path, default=Path("runs/compare"))
    args = parser.parse_args(argv)
    unknown = [m for m in args.methods if m not in PGN and m not in PEERS]
    if unknown:
        raise SystemExit(f"compare: unknown methods {unknown}; known: {[*PGN, *PEERS]}")
    results = run(args.envs, args.seeds, args.budget, args.methods, args.episodes, args.out)
    text = report(results, args.budget)
    (args.out / "compare.md").write_text("# pgn against TRPO and PPO\n\n" + text)
    print(text)


if __name__ == "__main__":
    main()
