"""pgn as an ordinary package: the configs ship inside it, and a built wheel works in a fresh
virtual environment outside the checkout."""

import subprocess
import sys
from pathlib import Path

import pytest

import pgn
from pgn.trainer.cli import CONFIG_DIR

ROOT = Path(__file__).resolve().parent.parent


def test_the_configs_are_found_beside_the_package_and_the_version_is_the_projects():
    assert Path(CONFIG_DIR) == Path(pgn.__file__).resolve().parent / "conf"
    assert (Path(CONFIG_DIR) / "config.yaml").exists()
    assert (Path(CONFIG_DIR) / "experiment" / "arm_small.yaml").exists()
    version = next(
        line.split('"')[1]
        for line in (ROOT / "pyproject.toml").read_text().splitlines()
        if line.startswith("version = ")
    )
    assert pgn.__version__ == version


@pytest.mark.slow
def test_a_built_wheel_installs_and_runs_outside_the_checkout(tmp_path):
    def run(*command, cwd=tmp_path, timeout=900):
        done = subprocess.run(command, cwd=cwd, capture_output=True, text=True, timeout=timeout)
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
        return done.stdout

    run(sys.executable, "-m", "build", "--wheel", "--outdir", str(tmp_path / "dist"), str(ROOT))
    (wheel,) = (tmp_path / "dist").glob("pgn-*.whl")
    run(sys.executable, "-m", "venv", str(tmp_path / "venv"))
    bin_dir = tmp_path / "venv" / "bin"
    run(str(bin_dir / "pip"), "install", "-q", str(wheel))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    assert "optimiser:" in run(str(bin_dir / "pgn"), "--cfg", "job", cwd=elsewhere)
    out = run(
        str(bin_dir / "pgn"),
        "iterations=3",
        "progress=false",
        f"hydra.run.dir={tmp_path / 'run'}",
        cwd=elsewhere,
    )
    assert "after 3 iterations" in out and (tmp_path / "run" / "summary.json").exists()
    assert run(str(bin_dir / "pgn"), "--version", cwd=elsewhere).strip() == f"pgn {pgn.__version__}"
    policy = ROOT / "tests" / "data" / "bertsekas_initial.dat"
    played = run(str(bin_dir / "pgn-tetris"), "play", str(policy), "--games", "200", cwd=elsewhere)
    assert "lines per game (s.e.) over 200 games" in played
    # the installed package is the wheel's, not this checkout
    located = run(str(bin_dir / "python"), "-c", "import pgn; print(pgn.__file__)", cwd=elsewhere)
    assert str(tmp_path / "venv") in located
