"""pgn.experiments.tetris_claim (issue 8, item 3): paired log scores at the marks, Holm over a
mark's pairs, the verdict, and the repetitions the power calculation asks for."""

import math

import numpy as np
import pytest

from pgn.experiments import tetris_claim as claim
from pgn.experiments.paired import sample_size


def values(ratio, noise, repetitions=8, seed=0):
    """Curves log(1 + L) over 31 iterations: every optimiser's repetition r shares a random
    level; approximate Newton's is log(ratio) + noise x (+1, -1, +2, -2, ...) higher, so its
    differences have mean exactly log(ratio)."""
    levels = np.random.default_rng(seed).normal(3.0, 1.0, repetitions)
    pattern = np.array([(r // 2 + 1) * (1 if r % 2 == 0 else -1) for r in range(repetitions)])
    out = {}
    for name in claim.OPTIMISERS:
        lead = math.log(ratio) + noise * pattern if name == claim.REFERENCE else 0 * pattern
        out[name] = {r: np.full(31, levels[r] + lead[r]) for r in range(repetitions)}
    return out


def test_a_twofold_lead_with_some_noise_is_supported_against_every_other():
    found = claim.pairs(values(2.0, 0.1), 30)
    assert [e["other"] for e in found] == ["steepest", "natural", "diagonal_newton"]
    for e in found:
        assert math.exp(e["t"].mean) == pytest.approx(2.0, rel=1e-12)
        assert math.exp(e["t"].low) < 2.0 < math.exp(e["t"].high)
        assert e["verdict"] == "supported" and e["holm"] >= e["t"].p
        assert e["needed"]["2x"] == sample_size(e["t"].sd, math.log(2), claim.ALPHA, 0.8)
        assert e["needed"]["25%"] > e["needed"]["2x"]


def test_no_difference_is_inconclusive_and_the_report_says_so():
    data = values(1.0, 0.5)
    found = claim.pairs(data, 12)
    assert all(e["verdict"] == "inconclusive" for e in found)
    text = claim.report(data, "settings")
    assert text.count("| inconclusive |") >= 2 and "| approximate_newton | 8 |" in text
    lowest = min(range(8), key=lambda r: data["steepest"][r][12])
    assert f"{math.exp(data['steepest'][lowest][12]):,.1f} ({lowest}) |" in text


def test_a_trailing_reference_is_not_supported():
    found = claim.pairs(values(0.5, 0.1), 30)
    assert {e["verdict"] for e in found} == {"not supported"}


def test_scores_read_the_policy_of_each_iteration_and_the_final_games(tmp_path):
    """History row k + 1's estimate was played at w_k; the summary's objective is the final
    policy's on fresh games: log(1 + L_k) for k = 0..iterations, L_0 from row 1."""
    import json

    run = tmp_path / "optimiser=natural" / "seeds.repetition=3"
    run.mkdir(parents=True)
    (run / "config.yaml").write_text("optimiser:\n  name: natural\nseeds:\n  repetition: 3\n")
    rows = [{"iteration": 0}] + [{"iteration": k, "objective/estimate": 10.0 * k} for k in (1, 2)]
    (run / "history.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (run / "summary.json").write_text(json.dumps({"objective": 99.0}))
    curve = claim.scores(tmp_path)["natural"][3]
    np.testing.assert_allclose(curve, np.log1p([10.0, 20.0, 99.0]), rtol=1e-15)


def test_steps_count_the_top_of_the_set_the_back_offs_and_the_largest_weights(tmp_path):
    """Two runs: one took 128 (the set's top) in 1 of 2 iterations and reached |w| = 5; the other
    backed off below its best score's step once (a tolerance's run) and stayed at |w| = 2."""
    import json

    for repetition, taken, best, params in (
        (0, (128.0, 8.0), (128.0, 8.0), ([1.0, 0.0], [3.0, 4.0], [0.0, 1.0])),
        (1, (2.0, 8.0), (32.0, 8.0), ([0.0, 1.0], [0.0, 2.0], [1.0, 1.0])),
    ):
        run = tmp_path / f"seeds.repetition={repetition}"
        run.mkdir()
        (run / "config.yaml").write_text(
            "optimiser:\n  name: natural\nseeds:\n  repetition: 0\nstep:\n"
            "  candidates: [0.5, 2.0, 8.0, 32.0, 128.0]\n"
        )
        rows = [{"iteration": 0, "params": params[0]}] + [
            {"iteration": k, "params": params[k], "step/unit_step": taken[k - 1],
             "step/argmax_step": best[k - 1]} for k in (1, 2)]  # fmt: skip
        (run / "history.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
        (run / "summary.json").write_text("{}")
    found = claim.steps(tmp_path)["natural"]
    np.testing.assert_array_equal(found["top"], [0.5, 0.0])
    np.testing.assert_array_equal(found["backed_off"], [0.0, 0.5])
    np.testing.assert_array_equal(found["largest_norm"], [5.0, 2.0])
    text = claim.report(values(2.0, 0.1), "settings", {"natural": found})
    assert "| natural | 2 | 25.0% | 25.0% | 4 | 5 |" in text


def test_the_repetitions_added_later_are_also_reported_alone():
    """16 repetitions: the pooled table pairs all 16, the replication's the 4 from REPLICATION
    on (their own mean difference, not the pooled one); 12 repetitions: no replication table."""
    data = values(2.0, 0.1, repetitions=16)
    for name in claim.OPTIMISERS:  # the replication's lead is 4x, the first 12's 2x
        if name == claim.REFERENCE:
            for r in range(claim.REPLICATION, 16):
                data[name][r] = data[name][r] + math.log(2.0)
    pooled = claim.pairs(data, 30)
    alone = claim.pairs(data, 30, since=claim.REPLICATION)
    assert {e["n"] for e in pooled} == {16} and {e["n"] for e in alone} == {4}
    assert all(math.exp(e["t"].mean) == pytest.approx(4.0, rel=1e-12) for e in alone)
    text = claim.report(data, "settings")
    assert text.count("| 30 | approximate_newton vs steepest | 16 |") == 1
    assert text.count("| 30 | approximate_newton vs steepest | 4 | 4.000") == 1
    assert "Replication" not in claim.report(values(2.0, 0.1, repetitions=12), "settings")


def test_the_tolerance_variant_runs_on_its_own_seeds_and_is_reported_under_its_own_name(
    tmp_path, monkeypatch
):
    """--tolerance 1 --master 1 adds exactly step.tolerance=1 and seeds.master=1 to the sweep and
    names its report after OUT; the protocol itself adds neither; bad values are named."""
    jobs = []
    monkeypatch.setattr(claim, "run_jobs", lambda given, workers=2: jobs.extend(given))
    monkeypatch.setattr(claim, "figure", lambda values, path: path.write_bytes(b""))  # no runs
    out = tmp_path / "tetris_claim_cautious"
    claim.main(["--repetitions", "2", "--tolerance", "1", "--master", "1", "--out", str(out)])
    assert [a for a in jobs[0] if a.startswith(("step.", "seeds."))] == [
        "seeds.n_experiments=2", "step.tolerance=1", "seeds.master=1"]  # fmt: skip
    text = (out / "tetris_claim_cautious.md").read_text()
    assert "--tolerance 1 --master 1" in text and "within 1 standard errors" in text
    jobs.clear()
    claim.main(["--repetitions", "2", "--out", str(tmp_path / "tetris_claim")])
    assert [a for a in jobs[0] if a.startswith(("step.", "seeds."))] == ["seeds.n_experiments=2"]
    assert "standard errors" not in (tmp_path / "tetris_claim" / "tetris_claim.md").read_text()
    with pytest.raises(SystemExit, match="--tolerance must be finite and >= 0.*got -1.0"):
        claim.main(["--tolerance", "-1", "--out", str(out)])
