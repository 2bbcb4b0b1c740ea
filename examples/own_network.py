"""Approximate Newton for your own PyTorch network on a Gymnasium environment, without the
trainer (README: "Use it on your own problem").

    python examples/own_network.py [--env CartPole-v1] [--iterations 30] [--episodes 16]

Any torch.nn.Module that maps a batch of observations to the head's inputs (logits for
Discrete actions; means for a Box, with state-independent log-stds appended by TorchPolicy)
works: TorchPolicy reads its parameters as one flat vector w. The direction solves
(-H2) p = grad U by conjugate gradients on H2-vector products (no d x d matrix); the step is
chosen from a step-size set on common random numbers, as the trainer's step=step_set does.
"""

from __future__ import annotations

import argparse

import torch

import pgn


def main(argv: list[str] | None = None) -> list[float]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("--iterations", type=int, default=30)
    parser.add_argument("--episodes", type=int, default=16)
    parser.add_argument("--max-steps", type=int, default=500)
    args = parser.parse_args(argv)

    env = pgn.GymnasiumVector(args.env, num_envs=args.episodes, vectorization="sync")
    inputs = env.obs_shape[0]
    torch.manual_seed(0)  # your network, initialised your way
    network = torch.nn.Sequential(
        torch.nn.Linear(inputs, 32, dtype=torch.float64),
        torch.nn.Tanh(),
        torch.nn.Linear(32, env.n_actions, dtype=torch.float64),
    )
    head = "categorical" if env.discrete else "gaussian"
    policy = pgn.TorchPolicy(network, head, env.n_actions)
    sampling = pgn.EpisodeSampling(env, policy, max_steps=args.max_steps, gamma=0.99)
    step = pgn.StepSet((0.25, 0.5, 1.0, 2.0, 4.0))
    seeds = pgn.SeedPlan(master=0, n_experiments=1, n_iterations=args.iterations)
    direction_seeds, step_seeds = seeds.matrix("direction")[0], seeds.matrix("step_search")[0]

    def evaluate(params, seed):
        returns, _, samples = sampling.returns(params, seed)
        return pgn.Evaluation(returns.mean().item(), samples)

    w, history = policy.initial(), []
    for k in range(args.iterations):
        stats = sampling(w, seed=int(direction_seeds[k]))
        direction = pgn.approximate_newton_cg(stats, tolerance=1e-4, max_iterations=25)
        chosen = step(w, direction, evaluate, iteration=k + 1, seed=int(step_seeds[k]))
        w = w + chosen.size * direction.vector
        history.append(stats.info["return"])
        print(
            f"iteration {k + 1}: mean return {stats.info['return']:.1f}, "
            f"CG {direction.diagnostics.get('cg_iterations')} products, "
            f"step {chosen.info.get('unit_step')}"
        )
    env.close()
    return history


if __name__ == "__main__":
    main()
