"""One iteration of the actor-critic estimator (issue 23): `env=gymnasium`'s preset (4
sub-environments x 512 steps, the MLP policy and critic it builds) with env.episodes=continue,
on CartPole-v1, Pendulum-v1 and Hopper-v5. Its parts, timed in one process on one thread and
compared with the floor, the same 2,048 steps of the bare Gymnasium vector environment with
random actions:

    collect      the policy's sampling and the environment's steps (step_batches.collect)
    estimate     all of StepSampling: collect, GAE, the per-environment gradients, the critic's fit
    direction    one direction on that estimate: approximate Newton with the full H2 and with its
                 Gauss-Newton part, natural gradient (10 CG products each, damping 0.1)
    checkpoint   what the trainer copies into the checkpoint every iteration, the task's state:
                 the critic, and the running episodes with their simulators (simulator_state)
"""

from __future__ import annotations

import copy
import time
from functools import partial

import numpy as np
import torch

REPEATS = 3  # interleaved; the median is reported
ENVS = ("CartPole-v1", "Pendulum-v1", "Hopper-v5")


def _task(env_id: str):
    from pgn.tasks import TaskContext, build_task
    from pgn.trainer.cli import compose
    from pgn.trainer.config import typed

    cfg = compose("env=gymnasium", f"env.id={env_id}", "policy=mlp", "env.episodes=continue")
    env = typed(cfg, "env")
    return env, build_task(env, TaskContext(0, 0, policy=cfg.policy))


def _bare(vector, steps: int, seed: int) -> None:
    g = torch.Generator().manual_seed(seed)
    vector.reset(list(range(seed, seed + vector.num_envs)))
    for _ in range(steps):
        if vector.discrete:
            action = torch.randint(vector.n_actions, (vector.num_envs,), generator=g)
        else:
            action = torch.rand(vector.num_envs, vector.n_actions, generator=g, dtype=torch.float64)
        vector.transition(action)


def _clock(work) -> tuple[float, object]:
    """(seconds, result) of work()."""
    begun = time.perf_counter()
    result = work()
    return time.perf_counter() - begun, result


PARTS = ("bare", "collect", "estimate", "full", "gauss_newton", "natural", "checkpoint")


def _one(env_id: str) -> tuple[int, dict[str, float]]:
    """(policy parameters, {part: median seconds})."""
    from pgn.directions import approximate_newton_cg, natural_cg
    from pgn.estimators.step_batches import collect

    env, task = _task(env_id)
    sampling, w = task.estimate, task.initial  # StepSampling: the preset's rollout=steps
    times = {name: [] for name in PARTS}
    for r in range(REPEATS):
        seed = 100 + r
        vector = sampling.stream.env
        times["bare"].append(_clock(partial(_bare, vector, env.n_steps, seed))[0])
        work = partial(collect, vector, sampling.policy, w, seed, env.n_steps)
        times["collect"].append(_clock(work)[0])
        seconds, stats = _clock(partial(sampling, w, seed))
        times["estimate"].append(seconds)
        for curvature in ("full", "gauss_newton"):
            work = partial(approximate_newton_cg, stats, max_iterations=10, damping=0.1,
                           curvature=curvature)  # fmt: skip
            times[curvature].append(_clock(work)[0])
        times["natural"].append(
            _clock(partial(natural_cg, stats, max_iterations=10, damping=0.1))[0]
        )
        times["checkpoint"].append(_clock(lambda: copy.deepcopy(task.state()))[0])
    task.close()
    return len(w), {name: float(np.median(values)) for name, values in times.items()}


def _cell(found: dict[str, float], part: str) -> str:
    ratio = found[part] / found["bare"]
    return f"{found[part] * 1e3:.0f} ms ({ratio:.{2 if ratio < 0.1 else 1}f}x)"


def run() -> list[str]:
    torch.set_num_threads(1)
    lines = [
        "| environment | parameters (policy) | bare env, 2,048 random steps | collect | "
        "whole estimate (collect, GAE, gradients, critic fit) | AN direction, full H2 | AN "
        "direction, Gauss-Newton | natural direction | checkpoint state (critic, episodes) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for env_id in ENVS:
        d, found = _one(env_id)
        lines.append(f"| {env_id} | {d:,} | " + " | ".join(_cell(found, k) for k in PARTS) + " |")
    intro = (
        "One iteration's parts at the `env=gymnasium` preset (4 x 512 steps) with "
        "`env.episodes=continue`, median of "
        f"{REPEATS} interleaved runs on one thread; in brackets, the time relative to the bare "
        "environment's 2,048 steps in the same run."
    )
    return [intro, "", *lines]


if __name__ == "__main__":
    print("\n".join(run()))
