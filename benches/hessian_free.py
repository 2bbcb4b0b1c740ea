"""One Hessian-free direction for an MLP policy (issue 10): time and peak memory of
approximate_newton_cg (20 conjugate-gradient steps on TorchPolicy's H2-vector products) and of
natural_cg (Fisher-vector products) at 10^3, 10^4 and 10^5 parameters, each size in a fresh
process so that its peak resident memory is its own. Nothing d x d is formed, so memory should
grow linearly in d."""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import time

BATCH = 512  # state-action samples
STEPS = 20  # CG products per direction


def _measure(width: int) -> dict:
    import torch

    from pgn import directions
    from pgn.core.statistics import Statistics
    from pgn.policies.derivatives import weighted_sum
    from pgn.policies.torch_policy import TorchPolicy

    torch.manual_seed(0)
    torch.set_num_threads(1)
    module = torch.nn.Sequential(
        torch.nn.Linear(8, width), torch.nn.Tanh(), torch.nn.Linear(width, width),
        torch.nn.Tanh(), torch.nn.Linear(width, 2),
    ).to(torch.float64)  # fmt: skip
    policy = TorchPolicy(module, "gaussian", 2)
    g = torch.Generator().manual_seed(1)
    w = policy.initial()
    obs = torch.randn(BATCH, 8, generator=g, dtype=torch.float64)
    actions = policy.sample(w, obs, g)
    weights = torch.rand(BATCH, generator=g, dtype=torch.float64)
    gradient = torch.func.grad(weighted_sum(policy.log_prob, obs, actions, weights))(w)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    stats = Statistics(
        objective=torch.tensor(0.0, dtype=torch.float64),
        gradient=gradient,
        h2_product=lambda v: policy.likelihood_hvp(w, obs, actions, weights, v),
        fisher_product=lambda v: policy.fisher_vector_product(w, obs, weights, v),
    )
    out = {"d": policy.n_params}
    for name in ("approximate_newton_cg", "natural_cg"):
        direction = getattr(directions, name)
        direction(stats, 1e-30, 2)  # warm-up
        started = time.perf_counter()
        direction(stats, 1e-30, STEPS)
        out[name] = time.perf_counter() - started
    out["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out["added_mb"] = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
    return out


def run() -> list[str]:
    rows = [
        f"| MLP (2 hidden tanh layers), {BATCH} samples | parameters d | approximate_newton_cg, "
        f"{STEPS} CG steps | natural_cg, {STEPS} CG steps | peak resident memory "
        "| memory added by the two directions | a dense d x d matrix would need |",
        "|---|---|---|---|---|---|---|",
    ]
    for width in (28, 96, 314):  # d ~ 1e3, 1e4, 1e5
        code = "import json; from benches.hessian_free import _measure; "
        code += f"print(json.dumps(_measure({width})))"
        result = json.loads(subprocess.run(
            [sys.executable, "-c", code], check=True, capture_output=True, text=True
        ).stdout.splitlines()[-1])  # fmt: skip
        dense = 8 * result["d"] ** 2 / 2**20
        rows.append(
            f"| width {width} | {result['d']:,} | {result['approximate_newton_cg'] * 1e3:.0f} ms "
            f"| {result['natural_cg'] * 1e3:.0f} ms | {result['peak_mb']:.0f} MB "
            f"| {result['added_mb']:.0f} MB | {dense:,.0f} MB |"
        )
    return rows
