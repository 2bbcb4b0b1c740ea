"""The trainer: determinism, kill-and-resume, shared seeds, config errors, TensorBoard output."""

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from hydra.errors import ConfigCompositionException
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

import pgn
import pgn.trainer.loop
from pgn.experiments.tabular import report
from pgn.trainer.checkpoint import CheckpointError
from pgn.trainer.config import ConfigError, RunError
from pgn.trainer.loop import train

ROOT = Path(__file__).resolve().parent.parent
PGN = [sys.executable, "-m", "pgn"]


def config(*overrides):
    return pgn.compose("progress=false", *overrides)


def history(run_dir):
    rows = [json.loads(line) for line in (run_dir / "history.jsonl").read_text().splitlines()]
    return [{k: v for k, v in row.items() if not k.startswith("time/")} for row in rows]


SAMPLED = ["env.estimator=forward", "step=step_set", "env.n_trajectories=20", "env.horizon=30"]


@pytest.mark.parametrize(
    "overrides", [["iterations=4"], ["iterations=4", *SAMPLED]], ids=["exact", "sampled"]
)
def test_same_seed_gives_bitwise_identical_runs(tmp_path, overrides):
    first = train(config(*overrides), tmp_path / "a")
    second = train(config(*overrides), tmp_path / "b")
    assert first["params"] == second["params"] and first["objective"] == second["objective"]
    assert history(tmp_path / "a") == history(tmp_path / "b")
    other = train(config(*overrides, "seeds.master=1"), tmp_path / "c")
    assert other["params"] != first["params"]


def train_killed_after(checkpoints: int, cfg, run_dir, monkeypatch) -> None:
    """Run the trainer, killing it (KeyboardInterrupt) right after its n-th checkpoint."""
    saved = pgn.trainer.loop.save_checkpoint
    calls = []

    def dies(path, state):
        saved(path, state)
        calls.append(state["iteration"])
        if len(calls) == checkpoints:
            raise KeyboardInterrupt("killed")

    monkeypatch.setattr(pgn.trainer.loop, "save_checkpoint", dies)
    with pytest.raises(KeyboardInterrupt):
        train(cfg, run_dir)
    monkeypatch.setattr(pgn.trainer.loop, "save_checkpoint", saved)


def test_killed_run_resumes_bitwise_identical(tmp_path, monkeypatch):
    overrides = ["iterations=6", *SAMPLED]
    reference = train(config(*overrides), tmp_path / "reference")
    train_killed_after(3, config(*overrides), tmp_path / "killed", monkeypatch)
    # killed between checkpoint 3 and its history line: the checkpoint is the truth on resume
    assert len(history(tmp_path / "killed")) == 3
    assert torch.load(tmp_path / "killed" / "checkpoint.pt")["iteration"] == 3
    resumed = train(config(*overrides, "resume=true"), tmp_path / "killed")
    assert resumed["params"] == reference["params"]
    assert history(tmp_path / "killed") == history(tmp_path / "reference")


def test_a_samples_budget_ends_a_run_at_the_first_iteration_that_spends_it(tmp_path):
    """The nonlinear system draws 50 x 80 samples an estimate and 200 x 80 a step-set score:
    with a budget of 100,000 the run stops at the first iteration whose samples/total reach it,
    its rows until then those of the run without a budget."""
    common = ["env=nonlinear", "step=step_set", "step.candidates=[0.5,1]", "iterations=6",
              "optimiser=steepest", "tensorboard=false"]  # fmt: skip
    train(config(*common), tmp_path / "free")
    free = history(tmp_path / "free")
    totals = [row["samples/total"] for row in free]
    expected = next(k for k, total in enumerate(totals) if total >= 100000)
    assert 1 < expected < 6
    summary = train(config(*common, "samples_budget=100000"), tmp_path / "budget")
    assert summary["stopped"] == {"iteration": expected, "reason": "samples_budget"}
    budget = history(tmp_path / "budget")
    untimed = lambda r: {k: v for k, v in r.items() if "time" not in k and k != "stopped"}  # noqa: E731
    assert [untimed(r) for r in budget] == [untimed(r) for r in free[: expected + 1]]


def test_a_step_tolerance_backs_off_to_the_smallest_step_within_it_in_a_sampled_run(tmp_path):
    """The nonlinear system's step-set scores average 200 trajectories: with step.tolerance=1
    every iteration takes the smallest candidate scoring within one standard error (logged) of
    the best one, and at least one iteration differs from the best-score rule."""
    candidates = (0.9, 1.0, 1.1, 1.2)  # near steps: scores within a standard error
    listed = ",".join(map(str, candidates))
    train(config("env=nonlinear", "step=step_set", f"step.candidates=[{listed}]",
                 "step.tolerance=1", "iterations=6", "optimiser=steepest", "tensorboard=false"),
          tmp_path)  # fmt: skip
    rows = history(tmp_path)[1:]
    for row in rows:
        scores = {a: row[f"step/score/{a:g}"] for a in candidates}
        assert row["step/argmax_step"] == max(candidates, key=scores.get)
        near = [a for a in candidates if scores[a] >= max(scores.values()) - row["step/stderr"]]
        assert row["step/unit_step"] == min(near) and row["step/stderr"] > 0
    assert any(row["step/unit_step"] != row["step/argmax_step"] for row in rows)


def test_a_run_directory_held_by_a_live_run_is_refused(tmp_path):
    import fcntl

    tmp_path.mkdir(exist_ok=True)
    with open(tmp_path / ".lock", "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)  # another live run
        with pytest.raises(ConfigError, match="another live pgn run holds"):
            train(config("iterations=2"), tmp_path)
    assert train(config("iterations=2"), tmp_path)["iterations"] == 2  # released: it runs


def scalars(run_dir) -> dict:
    events = EventAccumulator(str(run_dir / "tb"), size_guidance={"scalars": 0})
    events.Reload()
    return {t: [(e.step, e.value) for e in events.Scalars(t)] for t in events.Tags()["scalars"]}


def test_resumes_keep_every_tensorboard_point_once(tmp_path, monkeypatch):
    # regression: the purge on resume, keyed to iterations, wiped the by_samples/* curves (stepped
    # by samples), and resuming a finished run logged final/* again
    overrides = ["iterations=6", *SAMPLED]
    train(config(*overrides), tmp_path / "reference")
    for kill in (2, 2):
        train_killed_after(
            kill, config(*overrides, "resume=true"), tmp_path / "killed", monkeypatch
        )
    train(config(*overrides, "resume=true"), tmp_path / "killed")
    train(config(*overrides, "resume=true"), tmp_path / "killed")  # finished: nothing again
    reference, killed = scalars(tmp_path / "reference"), scalars(tmp_path / "killed")
    for tag in ("by_samples/objective/exact", "by_samples/objective/estimate", "final/objective"):
        assert [step for step, _ in killed[tag]] == [step for step, _ in reference[tag]], tag
    assert [v for _, v in killed["objective/exact"]] == [v for _, v in reference["objective/exact"]]
    assert len(reference["by_samples/objective/exact"]) == 6  # iterations 1-6 (0 drew none)


def test_resume_refuses_a_different_config_and_fresh_runs_refuse_old_checkpoints(tmp_path):
    train(config("iterations=2"), tmp_path)
    with pytest.raises(ConfigError, match="resume=False but .* already holds a checkpoint"):
        train(config("iterations=2"), tmp_path)
    named = r"another configuration: env.gamma \(checkpoint 0.9, now 0.5\), optimiser.floor"
    with pytest.raises(ConfigError, match=named):
        train(
            config("iterations=2", "env.gamma=0.5", "optimiser.floor=0.01", "resume=true"), tmp_path
        )
    # keys that change no number may differ
    train(config("iterations=2", "tensorboard=false", "threads=1", "resume=true"), tmp_path)


def test_a_finished_run_can_be_extended_to_the_longer_run(tmp_path):
    train(config("iterations=3"), tmp_path / "extended")
    train(config("iterations=6", "resume=true"), tmp_path / "extended")
    train(config("iterations=6"), tmp_path / "straight")
    assert history(tmp_path / "extended") == history(tmp_path / "straight")
    with pytest.raises(ConfigError, match="iterations=4 is below the 6 the checkpoint"):
        train(config("iterations=4", "resume=true"), tmp_path / "extended")
    anneal = ["step=linear_anneal", "env.estimator=forward", "env.horizon=20"]
    train(config("iterations=2", *anneal), tmp_path / "anneal")
    with pytest.raises(ConfigError, match=r"iterations \(checkpoint 2, now 4\)"):
        train(config("iterations=4", *anneal, "resume=true"), tmp_path / "anneal")


def test_pgn_resume_reads_the_runs_own_config(tmp_path, monkeypatch):
    overrides = ["iterations=5", *SAMPLED]
    reference = train(config(*overrides), tmp_path / "reference")
    train_killed_after(2, config(*overrides), tmp_path / "killed", monkeypatch)
    done = subprocess.run(
        [*PGN, "resume", str(tmp_path / "killed")], capture_output=True, text=True, cwd=ROOT
    )
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "killed" / "summary.json").read_text())
    assert summary["params"] == reference["params"]
    missing = subprocess.run([*PGN, "resume", str(tmp_path)], capture_output=True, text=True)
    assert missing.returncode == 2 and "holds no config.yaml" in missing.stderr


def test_every_optimiser_sees_the_same_seed_matrix(tmp_path):
    seeds = {}
    for optimiser, step in [("steepest", "step_set"), ("em", "fixed"), ("newton", "step_set")]:
        run = tmp_path / optimiser
        train(config("iterations=3", *SAMPLED, f"optimiser={optimiser}", f"step={step}"), run)
        seeds[optimiser] = [(r["seed/direction"], r["seed/step"]) for r in history(run)[1:]]
    assert seeds["steepest"] == seeds["em"] == seeds["newton"]
    assert len(set(seeds["em"])) == 3


def test_each_iteration_estimates_with_its_own_seed_of_the_matrix(tmp_path):
    """The logged seed/direction of iteration k is the seed matrix's (repetition, k - 1) entry,
    and it is the one the estimate used: the sampled statistics at w_{k-1} drawn again with it
    give the logged objective/estimate bit for bit (a trainer that reused one seed for every
    iteration would log the matrix but estimate from the wrong stream)."""
    from pgn.core.seeds import SeedPlan
    from pgn.tasks import TaskContext, build_task
    from pgn.trainer.config import validate

    cfg = config("iterations=4", *SAMPLED, "optimiser=steepest", "seeds.repetition=2")
    train(cfg, tmp_path)
    rows = history(tmp_path)
    plan = SeedPlan(cfg.seeds.master, cfg.seeds.n_experiments, cfg.iterations)
    matrix = plan.matrix("direction")[2]
    env = validate(cfg)
    task = build_task(
        env,
        TaskContext(int(plan.per_experiment("problem")[2]), int(plan.per_experiment("init")[2])),
    )
    for k in range(1, 5):
        assert rows[k]["seed/direction"] == int(matrix[k - 1])
        params = torch.tensor(rows[k - 1]["params"], dtype=torch.float64)
        again = task.estimate(params, int(matrix[k - 1])).objective.item()
        assert again == rows[k]["objective/estimate"]


@pytest.mark.parametrize(
    "override, message",
    [
        ("env.gamma=1.5", r"env.gamma=1.5 is invalid: must lie in \[0, 1\)"),
        ("optimiser.name=adam", "optimiser.name='adam' is invalid"),
        ("+env.colour=3", "env.colour is invalid: Key 'colour' not in 'TabularEnvConfig'"),
        ("env.n_states=many", "Error merging override env.n_states=many"),  # Hydra's own
        ("env.init_scale=inf", "env.init_scale=inf is invalid: must be finite"),
        ("step.initial=inf", "step.initial=inf is invalid: must be finite"),
        (
            "step=step_set step.candidates=[1,nan]",
            r"step.candidates=\[1.0, nan\] is invalid: must be finite",
        ),
        ("threads=1000", r"threads=1000 is invalid: must lie in \[1, \d+\] \(the cores\)"),
        ("env.n_features=100000", r"env.n_features=100000 is invalid: .* would need 3.58e\+03 GiB"),
        (
            "seeds.repetition=9",
            r"seeds.repetition=9 is invalid: must lie in \[0, seeds.n_experiments=8\)",
        ),
        ("optimiser=em", "optimiser=em takes step=fixed"),
        (
            "step=step_set step.tolerance=-0.5",
            r"step=step_set is invalid: StepSet: tolerance must be finite and >= 0, got -0.5",
        ),
        ("step.alpha=0.5", "Could not override 'step.alpha'"),  # Hydra's: not line_search's key
        ("patience=0", "patience=0 is invalid: must be null or >= 1"),
        ("samples_budget=0", "samples_budget=0 is invalid: must be null or >= 1"),
        ("patience_tolerance=-1", r"patience_tolerance=-1.0 is invalid: must lie in \[0, 1\)"),
        ("patience=5", "patience=5: only a run whose objective is computed exactly"),
    ],
)
def test_bad_config_values_are_named(tmp_path, override, message):
    """Each is refused at start-up with its full key named (regression: inf passed `> 0`), by
    pgn's checks or, for a type or a key of another option, by Hydra's composition."""
    with pytest.raises((ConfigError, ConfigCompositionException), match=message):
        train(config(*override.split()), tmp_path)


def test_cli_reports_a_bad_value_without_a_traceback(tmp_path):
    done = subprocess.run(
        [*PGN, "env.gamma=1.5", f"hydra.run.dir={tmp_path}"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert done.returncode == 2
    assert "pgn: config: env.gamma=1.5 is invalid" in done.stderr
    assert "Traceback" not in done.stderr


def test_tensorboard_events_and_provenance(tmp_path):
    train(config("iterations=3"), tmp_path)
    files = os.listdir(tmp_path / "tb")
    assert len(files) == 1 and files[0].startswith("events.out.tfevents")  # one file, no sub-runs
    events = EventAccumulator(str(tmp_path / "tb"), size_guidance={"scalars": 0})
    events.Reload()
    tags = set(events.Tags()["scalars"])
    for tag in (
        "objective/exact",
        "objective/estimate",
        "step/size",
        "direction/norm",
        "direction/condition",
        "time/iteration",
        "final/objective",
    ):
        assert tag in tags, tag
    assert not any(t.startswith("by_samples/") for t in tags)  # exact: no samples to plot against
    assert [e.step for e in events.Scalars("objective/exact")] == [0, 1, 2, 3]
    assert "provenance" in "".join(events.Tags()["tensors"])
    plugins = events.PluginTagToContent("hparams")
    assert "_hparams_/experiment" in plugins and "_hparams_/session_start_info" in plugins
    record = json.loads((tmp_path / "provenance.json").read_text())
    assert record["config"]["optimiser"]["name"] == "approximate_newton"
    assert record["packages"]["torch"].startswith("2.13") and "git_dirty" in record


def test_multirun_sweep_with_the_joblib_launcher(tmp_path):
    done = subprocess.run(
        [
            *PGN,
            "-m",
            "optimiser=steepest,natural",
            "seeds.master=0,1",
            "iterations=2",
            "progress=false",
            "hydra/launcher=joblib",
            "hydra.launcher.n_jobs=2",
            f"hydra.sweep.dir={tmp_path}",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    # regression: jobs that differed only in seeds.master shared one directory (and collided)
    summaries = sorted(tmp_path.rglob("summary.json"))
    assert len(summaries) == 4
    for path in summaries:
        job = path.parent.relative_to(tmp_path).parts
        assert job[1].startswith("optimiser=") and job[2].startswith("seeds.master=")
        record = json.loads((path.parent / "provenance.json").read_text())
        assert f"seeds.master={record['config']['seeds']['master']}" == job[2]
    text = report(tmp_path, tmp_path / "out" / "tabular", "sweep")
    assert (tmp_path / "out" / "tabular.png").stat().st_size > 0
    assert text.count("| exact | ") == 2 and "steepest" in text and "natural" in text


@pytest.mark.slow
def test_sigkilled_cli_run_resumes_to_the_uninterrupted_result(tmp_path):
    """A real SIGKILL of the `pgn` process mid-run, then resume=true from the command line."""
    import signal
    import time

    args = ["iterations=30", "progress=false", *SAMPLED, "env.n_trajectories=200"]
    reference = subprocess.run(
        [*PGN, *args, f"hydra.run.dir={tmp_path / 'reference'}"], cwd=ROOT, timeout=600
    )
    assert reference.returncode == 0
    run_dir = tmp_path / "killed"
    lines = run_dir / "history.jsonl"
    process = subprocess.Popen([*PGN, *args, f"hydra.run.dir={run_dir}"], cwd=ROOT)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and process.poll() is None:
            if lines.exists() and lines.read_text().count("\n") >= 6:
                break
            time.sleep(0.02)
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait()
    assert not (run_dir / "summary.json").exists()
    resumed = subprocess.run(
        [*PGN, *args, "resume=true", f"hydra.run.dir={run_dir}"], cwd=ROOT, timeout=600
    )
    assert resumed.returncode == 0
    done = json.loads((run_dir / "summary.json").read_text())
    expected = json.loads((tmp_path / "reference" / "summary.json").read_text())
    assert done["params"] == expected["params"]
    assert history(run_dir) == history(tmp_path / "reference")


def test_checkpoints_do_not_grow_with_the_run_and_a_torn_history_line_is_repaired(
    tmp_path, monkeypatch
):
    train(config("iterations=2"), tmp_path / "short")
    train(config("iterations=12"), tmp_path / "long")
    short, long = ((tmp_path / d / "checkpoint.pt").stat().st_size for d in ("short", "long"))
    assert long < 1.1 * short
    rows = history(tmp_path / "long")
    assert all("time/checkpoint" in json.loads(line) for line in
               (tmp_path / "long" / "history.jsonl").read_text().splitlines()[1:])  # fmt: skip
    # a kill mid-append leaves half a line after the checkpoint's: resume cuts it off
    train_killed_after(2, config("iterations=12"), tmp_path / "torn", monkeypatch)
    path = tmp_path / "torn" / "history.jsonl"
    path.write_text(path.read_text() + '{"iteration": 3, "objec')
    train(config("iterations=12", "resume=true"), tmp_path / "torn")
    assert history(tmp_path / "torn") == rows


@pytest.mark.parametrize(
    "damage", [b"", b"\x00garbage\xff" * 50, "truncate"], ids=["empty", "random", "truncated"]
)
def test_a_damaged_checkpoint_is_named_with_a_way_out(tmp_path, monkeypatch, damage):
    train_killed_after(2, config("iterations=5"), tmp_path, monkeypatch)
    path = tmp_path / "checkpoint.pt"
    path.write_bytes(path.read_bytes()[:200] if damage == "truncate" else damage)
    with pytest.raises(CheckpointError, match=r"checkpoint\.pt is damaged .* new directory"):
        train(config("iterations=5", "resume=true"), tmp_path)


def test_a_diverging_run_stops_named_and_writes_no_non_finite_number(tmp_path, monkeypatch):
    # regression: step.alpha=inf wrote -Infinity params and a NaN objective into history.jsonl;
    # validation now refuses it, and a step that overflows all the same stops the run
    from pgn.steps.base import Step

    overflowing = lambda step, n: lambda *a, **k: Step(math.inf)  # noqa: E731
    monkeypatch.setattr(pgn.trainer.loop.step_rules, "build", overflowing)
    with pytest.raises(RunError, match="diverged at iteration 1"):
        train(config("iterations=3"), tmp_path)
    text = (tmp_path / "history.jsonl").read_text()
    rows = [json.loads(line, parse_constant=lambda c: pytest.fail(c)) for line in text.splitlines()]
    assert [r["iteration"] for r in rows] == [0]


def test_a_run_closes_with_one_line_and_the_version_is_pgns(tmp_path):
    done = subprocess.run(
        [*PGN, "iterations=2", "progress=false", f"hydra.run.dir={tmp_path}"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert done.returncode == 0, done.stderr
    assert re.search(
        rf"pgn: {tmp_path}: objective [0-9.]+ after 2 iterations, [0-9.]+ s", done.stdout
    )
    version = subprocess.run([*PGN, "--version"], capture_output=True, text=True, cwd=ROOT)
    assert version.stdout.strip() == f"pgn {pgn.__version__}" and "Hydra" not in version.stdout
    assert json.loads((tmp_path / "provenance.json").read_text())["packages"]["numba"]


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_ctrl_c_and_sigterm_stop_after_the_iteration_and_print_the_resume(tmp_path, signum, code):
    """A scheduler's SIGTERM stops a run as Ctrl-C does: after the current iteration is written."""

    run_dir = tmp_path / "run"
    process = subprocess.Popen(
        # sampled, so it cannot stop early (a deterministic run may stop before the signal lands)
        [
            *PGN,
            "env.estimator=forward",
            "step=step_set",
            "iterations=2000",
            "progress=false",
            f"hydra.run.dir={run_dir}",
        ],  # fmt: skip
        cwd=ROOT,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while not (run_dir / "checkpoint.pt").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    process.send_signal(signum)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == code
    assert f"continue with: pgn resume {run_dir}" in stderr and "Traceback" not in stderr
    rows = (run_dir / "history.jsonl").read_text().splitlines()
    assert json.loads(rows[-1])["iteration"] == len(rows) - 1  # every row whole, none lost


@pytest.mark.parametrize(
    "override, message",
    [
        ("step.alpha=abc", "full_key: step.alpha"),
        ("optimiser=adam", "optimiser=adam: no such option"),
        ("hydra.run.dir=/proc/no/run", "hydra.run.dir=/proc/no/run: the run directory cannot be"),
    ],
)
def test_config_errors_that_hydra_catches_exit_2_too(tmp_path, override, message):
    # regression: type errors, unknown options and an unwritable directory exited 1 (the last
    # with a traceback)
    where = [] if override.startswith("hydra.run.dir") else [f"hydra.run.dir={tmp_path}"]
    done = subprocess.run([*PGN, override, *where], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 2 and message in done.stderr + done.stdout
    assert "Traceback" not in done.stderr


def test_each_preset_keeps_its_own_first_trial_bound():
    # the arm follows minFunc (first trial at most 1); the tabular protocol doubles unbounded:
    # with the bound, approximate Newton's exact-statistics runs fell from 8/8 to 0/8 at 99%
    assert config("experiment=arm_small").step.first_trial_max == 1.0
    assert config("experiment=tabular_compare").step.first_trial_max is None


def test_more_repetitions_resume_a_run_to_the_same_numbers(tmp_path, monkeypatch):
    """Repetition 1 of a 2-repetition plan, killed and resumed in a 6-repetition plan, equals
    repetition 1 run whole in the 6-repetition plan: the plan's rows are prefix-stable, so
    seeds.n_experiments is a harmless key."""
    small = ["iterations=4", "seeds.repetition=1", *SAMPLED]
    train_killed_after(2, config(*small, "seeds.n_experiments=2"), tmp_path / "grown", monkeypatch)
    train(config(*small, "seeds.n_experiments=6", "resume=true"), tmp_path / "grown")
    train(config(*small, "seeds.n_experiments=6"), tmp_path / "whole")
    assert history(tmp_path / "grown") == history(tmp_path / "whole")


def test_a_resumed_run_records_every_invocations_commit(tmp_path):
    """provenance.json keeps the first invocation's commit and dirty flag, and each resumption
    adds its own with the iteration it resumed at; codes() lists the distinct commits, so a run
    whose iterations came from two versions of the code can be refused by a report."""
    from pgn.trainer.provenance import code, codes

    train(config("iterations=2"), tmp_path)
    train(config("iterations=3", "resume=true"), tmp_path)
    record = json.loads((tmp_path / "provenance.json").read_text())
    assert [entry["iteration"] for entry in record["resumed"]] == [2]
    assert record["resumed"][0]["commit"] == record["git_commit"] == code()["commit"]
    assert codes(record)["commits"] == [code()["commit"]]
    other = {**record, "resumed": [*record["resumed"], {"commit": "f" * 40, "dirty": True}]}
    assert codes(other) == {"commit": code()["commit"], "dirty": True,
                            "commits": [code()["commit"], "f" * 40]}  # fmt: skip
