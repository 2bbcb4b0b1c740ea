"""pgn evaluate and pgn export on saved runs."""

import csv
import json
import subprocess

from pgn.trainer.loop import train
from pgn.trainer.saved import evaluate, export
from tests.test_train import PGN, ROOT, config


def test_evaluate_scores_the_final_policy_on_fresh_seeds(tmp_path):
    nonlinear = ["experiment=nonlinear_small", "iterations=2", "env.final_trajectories=40",
                 "step=inverse_sqrt", "optimiser=natural", "tensorboard=false"]  # fmt: skip
    summary = train(config(*nonlinear), tmp_path / "nonlinear")
    result = evaluate(tmp_path / "nonlinear", episodes=30)
    assert result["parameters"] == "final" and result["episodes"] == 30
    assert result["seed"] != evaluate(tmp_path / "nonlinear", seed=5)["seed"] == 5
    assert 0 <= result["objective"] <= 80 and result["objective_stderr"] > 0
    again = evaluate(tmp_path / "nonlinear", episodes=30)
    assert again == result  # fresh seeds, but the same ones each time
    train(config("iterations=2", "tensorboard=false"), tmp_path / "tabular")
    exact = evaluate(tmp_path / "tabular")
    assert (
        exact["exact_objective"]
        == json.loads((tmp_path / "tabular" / "summary.json").read_text())["objective"]
    )
    assert summary["evaluation"]["objective"] != result["objective"]  # not the training seed
    done = subprocess.run(
        [*PGN, "evaluate", str(tmp_path / "tabular"), "--json", str(tmp_path / "e.json")],
        capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    assert done.returncode == 0 and "exact objective" in done.stdout
    assert json.loads((tmp_path / "e.json").read_text())["iteration"] == 2


def test_export_writes_one_row_per_run_and_iteration(tmp_path):
    for optimiser in ("steepest", "natural"):
        train(config("iterations=3", f"optimiser={optimiser}", "tensorboard=false"),
              tmp_path / "sweep" / optimiser)  # fmt: skip
    assert export(tmp_path / "sweep", tmp_path / "out.csv") == 8
    with open(tmp_path / "out.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert {r["optimiser.name"] for r in rows} == {"steepest", "natural"}
    assert [r["iteration"] for r in rows if r["run"] == "natural"] == ["0", "1", "2", "3"]
    assert "params" not in rows[0] and rows[1]["objective/exact"]
