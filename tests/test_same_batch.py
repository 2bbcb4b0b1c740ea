"""pgn.experiments.same_batch: replays that must walk their originals' paths, each direction's
gains read from the right columns on either path, and the plan's test."""

import json
import math

import numpy as np
import pytest

from pgn.experiments import same_batch
from pgn.experiments.compare import directory_name
from pgn.trainer.loop import train
from tests.test_step_batches import STEPS
from tests.test_train import config

AN, NAT = same_batch.APPROXIMATE_NEWTON, same_batch.NATURAL
OPTIMISER = {AN: "optimiser=approximate_newton_network", NAT: "optimiser=natural_network"}


def row(own_size, gain, slope, shadow, **shadowed):
    values = {"size": 0.5, "surrogate_gain": 0.1, "gain_linear": 0.2, "metric_cosine": 0.6}
    return {"step/size": own_size, "step/surrogate_gain": gain, "direction/slope": slope,
            **{f"shadow/{shadow}/{k}": v for k, v in {**values, **shadowed}.items()}}  # fmt: skip


def test_each_directions_gains_come_from_its_own_columns_on_either_path():
    """On approximate Newton's path its gains are the run's own and natural gradient's the
    shadow's, and the other way round on natural gradient's; a zero step gains 0 whatever
    surrogate its last trial had."""
    rows = [row(2.0, 0.3, 0.25, "natural"), row(0.0, -0.4, 0.25, "natural", size=0.0)]
    m = same_batch.measures(rows, AN)
    assert m["g_an"].tolist() == [0.3, 0.0] and m["g_nat"].tolist() == [0.1, 0.0]
    assert m["linear_an"].tolist() == [0.5, 0.0] and m["linear_nat"].tolist() == [0.2, 0.2]
    assert m["an_larger"].tolist() == [1.0, 0.0] and m["cosine"].tolist() == [0.6, 0.6]
    rows = [row(2.0, 0.3, 0.25, "approximate_newton")]
    m = same_batch.measures(rows, NAT)
    assert (m["g_an"].tolist(), m["g_nat"].tolist()) == ([0.1], [0.3])
    assert (m["linear_an"].tolist(), m["linear_nat"].tolist()) == ([0.2], [0.5])


def test_bins_sum_to_the_runs_totals():
    values = {k: np.arange(23, dtype=float) for k in same_batch.MEASURES}
    bins = same_batch.binned(values)
    assert len(bins) == same_batch.BINS and sum(b["count"] for b in bins) == 23
    assert same_batch.totals({"bins": bins})["g_an"] == float(np.arange(23).sum())


@pytest.fixture(scope="module")
def originals(tmp_path_factory):
    runs = tmp_path_factory.mktemp("runs")
    for method, optimiser in OPTIMISER.items():
        train(config(*STEPS, optimiser, "iterations=4"), runs / directory_name(method) / "0")
    return runs


def test_a_replay_walks_its_originals_path_with_the_others_direction_beside(originals, tmp_path):
    record = same_batch.replay(originals, AN, 0, tmp_path)
    assert (record["path"], record["iterations"]) == (AN, 4)
    assert same_batch.totals(record)["count"] == 4
    replayed = tmp_path / directory_name(AN) / "0" / "config.yaml"
    natural = json.loads(json.dumps(config(*STEPS, OPTIMISER[NAT]).optimiser.name))
    assert f"name: {natural}" in replayed.read_text().split("shadow:")[1]
    ratios = same_batch.ratios(record)
    assert math.isfinite(ratios["R"]) and -1 <= ratios["cosine"] <= 1
    other = same_batch.replay(originals, NAT, 0, tmp_path)  # asks for H2_GN it never needed
    assert other["iterations"] == 4


def test_a_replay_that_leaves_its_path_voids_the_study(originals, tmp_path):
    history = originals / directory_name(NAT) / "0" / "history.jsonl"
    lines = history.read_text().splitlines()
    changed = json.loads(lines[2])
    changed["params"][0] += 1e-12
    history.write_text("\n".join([*lines[:2], json.dumps(changed), *lines[3:]]) + "\n")
    try:
        with pytest.raises(SystemExit, match="left its path at iteration 2"):
            same_batch.replay(originals, NAT, 0, tmp_path)
    finally:
        history.write_text("\n".join(lines) + "\n")


def test_the_plans_test_is_a_one_sample_t_on_log_r():
    """Two replays with R = e^-0.1 and e^-0.3: mean log R -0.2, s.d. 0.1414, t = -2 on 1 degree
    of freedom (Cauchy: p = 1 - 2 atan(2) / pi = 0.295), half-width 12.706 x 0.1."""

    def record(path, seed, r):
        bins = [{"count": 1, "g_an": r, "g_nat": 1.0, "linear_an": 1.0, "linear_nat": 1.0,
                 "cosine": 0.5, "an_larger": 0.0}]  # fmt: skip
        return {"path": path, "seed": seed, "iterations": 1, "seconds": 1.0, "bins": bins}

    records = [record(AN, 0, math.exp(-0.1)), record(NAT, 0, math.exp(-0.3))]
    text = same_batch.report(records, {"file": "x.yaml", "environment": "E", "seeds": [0],
                                       "alpha": 0.05})  # fmt: skip
    assert "| -0.2000 [-1.4706, +1.0706] | 0.819 [0.230, 2.917] | 0.295 | inconclusive |" in text
    assert f"| {AN} | 0 | 1 | 0.9048 | 1.0000 | 0.5000 | 0.000 | 1 |" in text


def test_the_study_publishes_its_report_records_and_time_and_resumes(originals, tmp_path):
    """main: both paths of seed 0 replayed in a spawned process, the report, its figure and
    its records published, wall_seconds.json written; a second invocation replays nothing and
    adds its time."""
    plan = tmp_path / "plan.yaml"
    plan.write_text("environment: CartPole-v1\nseeds: [0]\nalpha: 0.05\n")
    out, docs = tmp_path / "out", tmp_path / "docs"
    args = ["--runs", str(originals), "--seeds", "0", "--jobs", "1", "--out", str(out),
            "--publish", str(docs), "--plan", str(plan), "--name", "x"]  # fmt: skip
    same_batch.main(args)
    records = [json.loads(line) for line in (docs / "data" / "x.jsonl").read_text().splitlines()]
    assert [(r["path"], r["seed"]) for r in records] == [(AN, 0), (NAT, 0)]
    assert (
        (docs / "x.md")
        .read_text()
        .endswith(same_batch.report(records, {**same_batch.load_plan(plan)}))
    )
    assert (docs / "x.png").stat().st_size > 0
    first = json.loads((out / "wall_seconds.json").read_text())
    (out / directory_name(AN) / "0" / "history.jsonl").unlink()  # a replay would need it
    same_batch.main(args)
    assert json.loads((out / "wall_seconds.json").read_text()) > first


def test_runs_the_originals_lack_are_named_before_any_replay(tmp_path):
    with pytest.raises(SystemExit, match=r"no finished run to replay in .*approximate_newton"):
        same_batch.run(tmp_path / "nothing", [0], tmp_path / "out", 1)
    assert not (tmp_path / "out").exists()
