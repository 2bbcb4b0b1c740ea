"""The `pgn` command as a new user meets it: help that names every command, run directories that
two runs never share, a refused run that leaves a live run's record alone, a Ctrl-C during start-up
without a traceback, no progress bar in a pipe, and a way to check that two runs are the same."""

import os
import shutil
import signal
import subprocess
import time

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from pgn.trainer import cli
from pgn.trainer.loop import train
from pgn.trainer.run_dir import hold
from tests.test_train import PGN, ROOT, config


def test_help_names_every_command_and_resume_has_its_own(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    for command in ("pgn resume", "pgn evaluate", "pgn export", "pgn compare", "optimiser:"):
        assert command in out
    assert cli.main(["resume", "--help"]) == 0
    assert "usage: pgn resume RUN_DIR" in capsys.readouterr().out


def test_default_run_directories_carry_the_process_id():
    with initialize_config_dir(version_base="1.3", config_dir=cli.CONFIG_DIR):
        cfg = compose("config", return_hydra_config=True)
    run = OmegaConf.to_container(cfg.hydra.run, resolve=True)["dir"]
    assert run.startswith("runs/single/") and run.endswith(f"_{os.getpid()}")


def test_a_run_refused_by_a_live_runs_lock_leaves_that_run_untouched(tmp_path, capsys):
    run_dir = tmp_path / "live"
    train(config("iterations=2", "tensorboard=false"), run_dir)
    before = {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()}
    lock = hold(run_dir)  # the live run
    try:
        code = cli.main(["optimiser=natural", "resume=true", f"hydra.run.dir={run_dir}"])
    finally:
        lock.close()
    assert code == 2 and "another live pgn run holds" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()} == before
    assert not (run_dir / ".hydra").exists()


def test_ctrl_c_during_start_up_ends_without_a_traceback(tmp_path):
    process = subprocess.Popen(
        [*PGN, "iterations=5000", f"hydra.run.dir={tmp_path}"],
        cwd=ROOT,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(1.0)  # most likely inside the imports (torch alone takes about 2 s)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr


def test_a_progress_bar_writes_nothing_into_a_pipe(tmp_path, capsys):
    train(config("iterations=3", "tensorboard=false", "progress=true"), tmp_path / "run")
    assert "\r" not in capsys.readouterr().err  # pytest's capture is no terminal


def test_compare_finds_two_same_seed_runs_equal_and_another_seed_different(tmp_path, capsys):
    for name, master in (("a", 0), ("b", 0), ("c", 1)):
        train(config("iterations=3", f"seeds.master={master}", "tensorboard=false"),
              tmp_path / name)  # fmt: skip
    assert (tmp_path / "a" / "history.jsonl").read_bytes() != (
        tmp_path / "b" / "history.jsonl"
    ).read_bytes()  # timings differ
    assert cli.main(["compare", str(tmp_path / "a"), str(tmp_path / "b")]) == 0
    assert "hold the same numbers" in capsys.readouterr().out
    assert cli.main(["compare", str(tmp_path / "a"), str(tmp_path / "c")]) == 1
    assert "config.yaml differs" in capsys.readouterr().out
    shutil.copy(tmp_path / "c" / "history.jsonl", tmp_path / "b" / "history.jsonl")
    assert cli.main(["compare", str(tmp_path / "a"), str(tmp_path / "b")]) == 1
    assert "history.jsonl, entry 1: objective/exact" in capsys.readouterr().out
