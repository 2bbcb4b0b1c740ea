"""The reproduce driver's job queue: its single runs land where Hydra's multirun puts them."""

import subprocess
import sys

from pgn.experiments.reproduce import _sweep, run_jobs, sweep_jobs


def test_queued_jobs_land_in_the_multirun_directories(tmp_path, monkeypatch):
    """The preset sweeps seeds.repetition itself (hydra.sweeper.params); the command line's
    value replaces it, as in Hydra's basic sweeper: 2 x 2 jobs either way."""
    monkeypatch.chdir(tmp_path)
    common = ["iterations=1", "optimiser=steepest,natural", "seeds.repetition=0,1"]
    common += ["tensorboard=false"]
    multirun = _sweep("tabular_compare", tmp_path / "multirun", *common)
    subprocess.run([sys.executable, "-m", "pgn", "-m", *multirun], check=True, capture_output=True)
    run_jobs([_sweep("tabular_compare", tmp_path / "queued", *common)], workers=2)
    made = lambda root: sorted(  # noqa: E731
        str(p.parent.relative_to(root)) for p in root.rglob("summary.json")
    )
    assert made(tmp_path / "multirun") == made(tmp_path / "queued")
    assert len(made(tmp_path / "queued")) == 4 and len(sweep_jobs(multirun)) == 4
