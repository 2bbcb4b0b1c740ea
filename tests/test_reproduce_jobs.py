"""The reproduce driver's job queue: its single runs land where Hydra's multirun puts them."""

import subprocess
import sys

from pgn.experiments.jobs import run_jobs, sweep_jobs
from pgn.experiments.sweeps import _sweep


def test_queued_jobs_land_in_the_multirun_directories(tmp_path, monkeypatch):
    """The preset sweeps seeds.repetition itself (hydra.sweeper.params); the command line's
    value replaces it, as in Hydra's basic sweeper: 2 x 2 jobs either way."""
    monkeypatch.chdir(tmp_path)
    common = ["iterations=1", "optimiser=steepest,natural", "seeds.repetition=0,1"]
    common += ["tensorboard=false"]
    multirun = _sweep({"master": 0}, "tabular_compare", tmp_path / "multirun", *common)
    subprocess.run([sys.executable, "-m", "pgn", "-m", *multirun], check=True, capture_output=True)
    run_jobs([_sweep({"master": 0}, "tabular_compare", tmp_path / "queued", *common)], workers=2)
    made = lambda root: sorted(  # noqa: E731
        str(p.parent.relative_to(root)) for p in root.rglob("summary.json")
    )
    assert made(tmp_path / "multirun") == made(tmp_path / "queued")
    assert len(made(tmp_path / "queued")) == 4 and len(sweep_jobs(multirun)) == 4


def test_the_paper_scale_sweeps_three_tabular_sizes_into_their_own_directories(tmp_path):
    from pgn.experiments.sweeps import SCALES, tabular_sweeps

    paper = tabular_sweeps(SCALES["paper"], tmp_path)
    directories = sorted({o for job in paper for o in job if o.startswith("hydra.sweep.dir=")})
    assert directories == [f"hydra.sweep.dir={tmp_path / f'tabular_S{n}'}" for n in (10, 200, 50)]
    assert len(paper) == 12 and all("seeds.n_experiments=32" in job for job in paper)
    small = tabular_sweeps(SCALES["small"], tmp_path)
    assert len(small) == 4 and not any(o.startswith("env.n_states") for j in small for o in j)
