"""Train an SB3 algorithm from an RL zoo hyperparameter file, as the zoo's train.py does, for
approximate Newton too (the zoo itself does not know it).

    python -m pgn.sb3.train --algo an --env Hopper-v5 --hyperparams conf/zoo/an.yml
        [--seed 0] [--n-timesteps N] [--out runs/sb3]

The file is in the zoo's format (an entry per environment id: normalize, n_envs, n_timesteps,
policy, policy_kwargs, lin_ schedules, and the algorithm's arguments; read by
pgn.experiments.zoo); for `--algo an` an entry is TRPO's plus `h2_weights` and `curvature`.
Writes OUT/ALGO-ENV-SEED/model.zip, and vecnormalize.pkl where the entry normalises.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import yaml

ALGORITHMS = ("an", "trpo", "ppo")


def algorithm(name: str):
    if name == "an":
        from pgn.sb3 import ApproximateNewton

        return ApproximateNewton
    if name == "trpo":
        from sb3_contrib import TRPO

        return TRPO
    from stable_baselines3 import PPO

    return PPO


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m pgn.sb3.train", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--algo", choices=ALGORITHMS, required=True)
    parser.add_argument("--env", required=True)
    parser.add_argument("--hyperparams", type=Path, required=True, help="a zoo-format file")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-timesteps", type=int, help="default: the entry's n_timesteps")
    parser.add_argument("--out", type=Path, default=Path("runs/sb3"))
    args = parser.parse_args(argv)
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    from pgn.experiments import zoo

    try:
        table = yaml.safe_load(args.hyperparams.read_text())
        entry = zoo.preset(args.algo, args.env, table)
    except (OSError, yaml.YAMLError, ValueError) as error:
        raise SystemExit(f"pgn.sb3.train: {args.hyperparams}: {error}") from None
    env = make_vec_env(args.env, n_envs=entry.n_envs, seed=args.seed)
    if entry.normalize is not None:
        env = VecNormalize(env, **entry.normalize)
    try:
        model = algorithm(args.algo)(
            entry.policy,
            env,
            seed=args.seed,
            device="cpu",
            verbose=0,
            policy_kwargs=zoo.policy_keywords(entry.policy_kwargs) or None,
            **zoo.schedules(entry.arguments),
        )
    except (TypeError, ValueError) as error:  # a key the algorithm does not take, or its value
        raise SystemExit(f"pgn.sb3.train: {args.hyperparams}, {args.env}: {error}") from None
    model.learn(args.n_timesteps or entry.n_timesteps)
    out = args.out / f"{args.algo}-{args.env}-{args.seed}"
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / "model.zip")
    if entry.normalize is not None:
        env.save(str(out / "vecnormalize.pkl"))
    print(f"pgn.sb3.train: {out} ({model.num_timesteps} steps)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
