"""Throughput of the exact tabular oracle and the two sampling estimators."""

from __future__ import annotations

from functools import partial

import torch

from benches.common import interleaved
from pgn import exact
from pgn.core.seeds import generator
from pgn.envs.tabular import TabularMDP, gibbs_observer, random_mdp
from pgn.estimators import ForwardSampling, RecurrentState
from pgn.policies import GibbsPolicy


def run() -> list[str]:
    rows = ["| estimator | problem | time per call | throughput |", "|---|---|---|---|"]
    w = torch.zeros(6, dtype=torch.float64)
    for states in (12, 50, 200):
        problem = random_mdp(states, 4, 6, 0.9, generator(0))
        s = interleaved({"exact": partial(exact.tabular, *problem, w)}, repeats=3)["exact"]
        rows.append(
            f"| exact tabular (all six fields) | S={states}, A=4, d=6 | {s * 1e3:.1f} ms | |"
        )
    mdp, features = random_mdp(12, 4, 6, 0.9, generator(0))
    observe = gibbs_observer(features, mdp.legal)
    forward = ForwardSampling(mdp, observe, GibbsPolicy(6), 60, 1000, 0.9)
    s = interleaved({"f": lambda: forward(w, generator=generator(1))}, repeats=3)["f"]
    rows.append(
        f"| forward sampling | S=12, N=1000, H=60 | {s * 1e3:.0f} ms "
        f"| {60_000 / s:,.0f} samples/s |"
    )
    legal = mdp.legal.clone()
    legal[0, 1:] = False
    p1 = torch.zeros(12, dtype=torch.float64)
    p1[0] = 1
    cyclic = TabularMDP(mdp.P, mdp.R, p1, 0.9, legal=legal)
    recurrent = RecurrentState(
        cyclic, gibbs_observer(features, legal), lambda x: x == 0, GibbsPolicy(6), 2000, 256
    )
    result = {}

    def once():
        result["stats"] = recurrent(w, generator=generator(2))

    s = interleaved({"r": once}, repeats=3)["r"]
    steps = result["stats"].samples
    rows.append(
        f"| recurrent state (Algorithm 1) | S=12, 2000 cycles, 256 chains | {s * 1e3:.0f} ms "
        f"| {steps / s:,.0f} steps/s |"
    )
    return rows
