"""Lanes (seeds.lanes > 1): repetitions side by side in one process, each bit for bit the run it
would be alone, resumable like one, with compact histories and sparse checkpoints."""

import dataclasses
import json
import signal

import pytest
import torch
from omegaconf import OmegaConf

import pgn.trainer.loop
from pgn.trainer.cli import resume
from pgn.trainer.loop import train
from tests.test_train import config, history, train_killed_after

ARM = ["experiment=arm_small", "env.horizon=30", "iterations=12", "tensorboard=false"]


def same_runs(lane_dir, alone_dir):
    assert history(lane_dir) == history(alone_dir)
    lane, alone = (json.loads((d / "summary.json").read_text()) for d in (lane_dir, alone_dir))
    assert {k: v for k, v in lane.items() if k != "seconds"} == {
        k: v for k, v in alone.items() if k != "seconds"
    }


@pytest.mark.parametrize(
    "overrides",
    [
        [*ARM, "optimiser=approximate_newton", "step.method=wolfe", "env.noise=two_phase",
         "env.noise_release=5"],
        [*ARM, "optimiser=newton", "step.method=halving"],
        [*ARM, "optimiser=em", "step=fixed"],
        ["iterations=5", "env.estimator=forward", "step=step_set", "env.n_trajectories=20",
         "env.horizon=20"],
    ],
    ids=["arm-approximate-newton", "arm-newton", "arm-em", "tabular-sampled"],
)  # fmt: skip
def test_each_lane_equals_its_run_alone(tmp_path, overrides):
    """The arm's lanes share one compiled pass and one lockstep search; the sampled tabular
    task's lanes run one after another: either way a lane is its run alone, bit for bit."""
    summaries = train(config(*overrides, "seeds.repetition=1", "seeds.lanes=3"), tmp_path / "job")
    assert len(summaries) == 3
    for rep in (1, 2, 3):
        alone = tmp_path / f"alone{rep}"
        train(config(*overrides, f"seeds.repetition={rep}"), alone)
        same_runs(tmp_path / "job" / f"seeds.repetition={rep}", alone)


def test_a_killed_lanes_job_with_sparse_checkpoints_resumes_to_the_same_runs(tmp_path, monkeypatch):
    """checkpoint_every=4: a job killed at its second round of checkpoints (lanes at iteration
    8, one lane's checkpoint written, the others at 4) resumes, by `pgn resume JOB_DIR`, to the
    uninterrupted runs; its compact histories (no parameters, no diagnostics) are cut back to
    each lane's checkpoint."""
    overrides = [*ARM, "optimiser=natural", "step.method=interpolation", "history=compact",
                 "checkpoint_every=4", "seeds.lanes=3"]  # fmt: skip
    train(config(*overrides), tmp_path / "reference")
    train_killed_after(4, config(*overrides), tmp_path / "job", monkeypatch)
    saved = [
        torch.load(tmp_path / "job" / f"seeds.repetition={r}" / "checkpoint.pt")["iteration"]
        for r in range(3)
    ]
    assert saved == [8, 4, 4]
    monkeypatch.chdir(tmp_path)
    assert resume(["job", "progress=false"]) == 0
    for r in range(3):
        lane = tmp_path / "job" / f"seeds.repetition={r}"
        same_runs(lane, tmp_path / "reference" / f"seeds.repetition={r}")
        rows = history(lane)
        assert len(rows) == 13 and "params" not in rows[5] and "direction/norm" not in rows[5]


def test_lanes_beyond_the_seed_matrix_are_refused():
    from pgn.trainer.config import ConfigError, validate

    with pytest.raises(ConfigError, match=r"seeds.lanes=9 is invalid"):
        validate(config("seeds.repetition=0", "seeds.lanes=9"))


_ADVANCE = pgn.trainer.loop._advance


def stall_lane_0(run, state, stats, direction, held, step, times, k, *shadowed):
    """pgn.trainer.loop._advance, with lane 0's search unable to move w from iteration 3 on."""
    if run.cfg.seeds.repetition == 0 and k >= 3:
        step = dataclasses.replace(step, size=0.0, objective=None, reason="no_progress")
    return _ADVANCE(run, state, stats, direction, held, step, times, k, *shadowed)


def test_lanes_that_stop_early_wait_for_the_rest(tmp_path, monkeypatch):
    """A lane whose search cannot move w stops (summary `stopped`) while the others go on."""
    monkeypatch.setattr(pgn.trainer.loop, "_advance", stall_lane_0)
    summaries = train(config(*ARM, "optimiser=steepest", "seeds.lanes=2"), tmp_path / "job")
    assert summaries[0]["stopped"] == {"iteration": 3, "reason": "no_progress"}
    assert summaries[1]["stopped"] is None and summaries[1]["iterations"] == 12


def test_a_checkpoint_from_before_lanes_existed_still_resumes(tmp_path):
    """Runs written before seeds.lanes was a key (their identity lacks it) resume when the run
    keeps seeds.lanes=1, and are refused with the key named when it does not."""
    from pgn.trainer.checkpoint import load_checkpoint, save_checkpoint
    from pgn.trainer.config import ConfigError

    run = tmp_path / "old"
    train(config("iterations=2"), run)
    state = load_checkpoint(run / "checkpoint.pt")
    identity = json.loads(state["identity"])
    del identity["seeds"]["lanes"]
    state["identity"] = json.dumps(identity, sort_keys=True)
    save_checkpoint(run / "checkpoint.pt", state)
    assert train(config("iterations=3", "resume=true"), run)["iterations"] == 3
    state = load_checkpoint(run / "checkpoint.pt")
    identity = json.loads(state["identity"])
    del identity["seeds"]["lanes"]
    identity["seeds"]["repetition"] = 5
    state["identity"] = json.dumps(identity, sort_keys=True)
    save_checkpoint(run / "checkpoint.pt", state)
    with pytest.raises(ConfigError, match=r"seeds.repetition \(checkpoint 5, now 0\)"):
        train(config("iterations=4", "resume=true"), run)


# what a checkpoint recorded when every direction and step rule shared one config dataclass
SHARED_OPTIMISER = {"floor": 1e-8, "cg_tolerance": 1e-10, "cg_iterations": 0, "cg_damping": 0.0}
SHARED_STEP = {"alpha": 1.0, "candidates": [0.1, 0.5, 1.0, 2.0, 4.0], "tolerance": 0.0,
               "method": "halving", "initialisation": "double", "initial": 1.0, "c1": 1e-4,
               "c2": 0.9, "first_trial_max": 1.0, "max_step": None, "max_evaluations": 60,
               "max_kl": 0.01}  # fmt: skip


@pytest.mark.parametrize("optimiser", ["approximate_newton", "steepest"])
def test_a_checkpoint_of_the_shared_optimiser_and_step_config_still_resumes(tmp_path, optimiser):
    """Such a checkpoint records every component's keys: the ones the run's direction and step
    rule never read are left out, the ones they read still count."""
    from pgn.trainer.checkpoint import load_checkpoint, save_checkpoint
    from pgn.trainer.config import ConfigError

    def rewrite(run, **changes):
        state = load_checkpoint(run / "checkpoint.pt")
        identity = json.loads(state["identity"])
        name = identity["optimiser"]["name"]
        identity["optimiser"] = {"name": name, **SHARED_OPTIMISER, **changes.get("optimiser", {})}
        identity["step"] = {"name": "line_search", **SHARED_STEP, **changes.get("step", {})}
        state["identity"] = json.dumps(identity, sort_keys=True)
        save_checkpoint(run / "checkpoint.pt", state)

    run = tmp_path / "old"
    train(config(f"optimiser={optimiser}", "iterations=2"), run)
    rewrite(run, step={"alpha": 3.0, "max_kl": 5.0})  # keys line_search never read
    saved = OmegaConf.load(run / "config.yaml")  # and its config.yaml as such a run wrote it
    saved.optimiser = {**saved.optimiser, **SHARED_OPTIMISER}
    saved.step = {**SHARED_STEP, **saved.step, "alpha": 3.0}
    (run / "config.yaml").write_text(OmegaConf.to_yaml(saved))
    assert resume([str(run), "iterations=3", "progress=false"]) == 0
    rewrite(run, step={"method": "wolfe"})  # a key it does read
    with pytest.raises(ConfigError, match=r"step.method \(checkpoint 'wolfe', now 'halving'\)"):
        train(config(f"optimiser={optimiser}", "iterations=4", "resume=true"), run)
    if optimiser == "approximate_newton":
        rewrite(run, optimiser={"floor": 1e-3})
        with pytest.raises(ConfigError, match=r"optimiser.floor \(checkpoint 0.001, now 1e-08\)"):
            train(config(f"optimiser={optimiser}", "iterations=4", "resume=true"), run)


def test_a_job_whose_lane_stopped_early_resumes_after_a_kill(tmp_path, monkeypatch):
    """Lane 0 stops at iteration 3; the job is killed after its checkpoints at 8 (lanes at 8, 8
    and the stopped one at 3) and resumed: the rest run on from 8, and every lane equals the
    uninterrupted job's."""
    monkeypatch.setattr(pgn.trainer.loop, "_advance", stall_lane_0)
    overrides = [*ARM, "optimiser=steepest", "seeds.lanes=3", "checkpoint_every=4"]
    train(config(*overrides), tmp_path / "reference")
    train_killed_after(6, config(*overrides), tmp_path / "job", monkeypatch)
    monkeypatch.setattr(pgn.trainer.loop, "_advance", stall_lane_0)
    summaries = train(config(*overrides, "resume=true"), tmp_path / "job")
    assert summaries[0]["stopped"]["iteration"] == 3 and summaries[1]["iterations"] == 12
    for r in range(3):
        lane = f"seeds.repetition={r}"
        same_runs(tmp_path / "job" / lane, tmp_path / "reference" / lane)


def history_rows(run_dir):
    return [json.loads(line) for line in (run_dir / "history.jsonl").read_text().splitlines()]


def test_a_lanes_time_is_its_share_of_the_batch():
    """Each lane is charged an equal share of the batched estimate and a share of the lockstep
    search in proportion to the evaluations its own search made (charging every lane the whole
    batch, or the search evenly, fails here)."""
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as scratch:
        overrides = [*ARM, "optimiser=approximate_newton", "step.method=wolfe", "seeds.lanes=3"]
        train(config(*overrides, "env.noise=fixed"), Path(scratch))
        rows = [history_rows(Path(scratch) / f"seeds.repetition={r}") for r in range(3)]
    uneven = 0
    for k in range(1, 13):
        lanes = [lane[k] for lane in rows if len(lane) > k]
        if len(lanes) < 2:
            continue
        estimates = {lane["time/estimate"] for lane in lanes}
        assert len(estimates) == 1
        rates = [lane["time/step"] / lane["step/evaluations"] for lane in lanes]
        assert max(rates) == pytest.approx(min(rates), rel=1e-9)
        uneven += len({lane["step/evaluations"] for lane in lanes}) > 1
    assert uneven > 0  # the searches differed in length, so the proportion was tested


def test_ctrl_c_writes_the_sparse_checkpoints_before_it_stops(tmp_path, monkeypatch):
    """With checkpoint_every=5 a Ctrl-C after iteration 3 still leaves every lane's checkpoint
    at iteration 3, so nothing already in history.jsonl is recomputed on resume."""
    from pgn.trainer.checkpoint import load_checkpoint

    written = []
    real_write = pgn.trainer.loop._write
    monkeypatch.setattr(
        pgn.trainer.loop, "_write", lambda *a: (real_write(*a), written.append(a[3]))[0]
    )

    class AskedAfterThree(pgn.trainer.loop.Interrupt):
        @property
        def asked(self):
            return signal.SIGINT if len(written) >= 6 else None  # 2 lanes x 3 iterations

        @asked.setter
        def asked(self, value):
            pass

    monkeypatch.setattr(pgn.trainer.loop, "Interrupt", AskedAfterThree)
    overrides = [*ARM, "optimiser=steepest", "seeds.lanes=2", "checkpoint_every=5"]
    with pytest.raises(KeyboardInterrupt):
        train(config(*overrides), tmp_path / "job")
    for r in range(2):
        state = load_checkpoint(tmp_path / "job" / f"seeds.repetition={r}" / "checkpoint.pt")
        assert state["iteration"] == 3
