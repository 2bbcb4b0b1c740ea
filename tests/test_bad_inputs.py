"""Bad input as a new user gives it: each case ends with pgn's own error, exit code 2, the value or
the file named, no traceback, and nothing already written changed. Grouped by where the input is
checked: at start-up from the config, by the command-line tools' arguments, and on a saved run
directory."""

import json
import math
import shutil

import pytest
import torch

from pgn.trainer import cli, tetris_cli
from pgn.trainer.loop import train
from tests.test_train import config

BERTSEKAS_FILE = "tests/data/bertsekas_initial.dat"
GYMNASIUM = ["env=gymnasium", "optimiser=approximate_newton_cg", "step=step_set"]


def refused(capsys, code: int, *needles: str) -> str:
    """Assert exit code 2 with every needle in stderr and no traceback; returns stderr."""
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, err
    return err


@pytest.mark.parametrize(
    "overrides, named",
    [
        (["iterations=1000000000000000"], "iterations=1000000000000000 is invalid: the seed"),
        (["iterations=100000000000000000000"], "iterations=100000000000000000000 is invalid"),
        (["seeds.n_experiments=1000000000000"], "seeds.n_experiments=1000000000000 is invalid"),
        (["env.n_states=20000"], "env.n_states=20000 is invalid: the dense transitions"),
        (["env.n_states=10000000"], "env.n_states=10000000 is invalid"),
        (["optimiser=5"], "optimiser=5: no such option"),
        (["seeds=5"], "seeds=5: no such option"),
        (["env=5"], "env=5: no such option"),
        (["optimiser=steepest,adam"], "optimiser=adam: no such option"),
        ([*GYMNASIUM, "env.id=no_such_pkg.envs:Foo-v0"], "No module named 'no_such_pkg'"),
        ([*GYMNASIUM, "env.id=CartPol-v1"], "env.id='CartPol-v1' is invalid"),
        ([*GYMNASIUM, "env.reward_offset=1e308"], "env.reward_offset=1e+308 is invalid"),
        (["+foo=1"], "foo=1 is invalid: no such key"),
        (["progress=2"], "progress='2' is invalid: must be true or false"),
        (["tensorboard=0"], "tensorboard='0' is invalid: must be true or false"),
    ],
)
def test_a_config_that_cannot_run_is_refused_at_start_up(tmp_path, capsys, overrides, named):
    code = cli.main([*overrides, f"hydra.run.dir={tmp_path / 'run'}"])
    refused(capsys, code, named)
    assert not (tmp_path / "run" / "checkpoint.pt").exists()


@pytest.mark.parametrize(
    "args, named",
    [
        (["play", BERTSEKAS_FILE, "--seed", "-1"], "-1 is not a seed"),
        (["play", BERTSEKAS_FILE, "--seed", str(2**70)], "is not a seed"),
        (["play", BERTSEKAS_FILE, "--games", "1"], "1 is invalid: it must be >= 2"),
        (["watch", BERTSEKAS_FILE, "--frames", "0"], "0 is invalid: it must be >= 1"),
        (["watch", BERTSEKAS_FILE, "--placements", "0"], "0 is invalid: it must be >= 1"),
        (["watch", BERTSEKAS_FILE, "--delay", "-1"], "-1 is invalid: it must be finite"),
        (["watch", BERTSEKAS_FILE, "--png", "{tmp}"], "is a directory, not a file to write"),
        (["watch", BERTSEKAS_FILE, "--gif", "{tmp}"], "is a directory, not a file to write"),
        (["watch", BERTSEKAS_FILE, "--png", "/proc/no/x.png"], "cannot be written"),
    ],
)
def test_pgn_tetris_names_a_bad_argument_before_it_plays(tmp_path, capsys, args, named):
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    refused(capsys, tetris_cli.main(args), named)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished tabular run of 3 iterations (copied by each test that damages it)."""
    run_dir = tmp_path_factory.mktemp("finished") / "run"
    train(config("iterations=3", "tensorboard=false"), run_dir)
    return run_dir


def copy_of(finished, tmp_path, unfinished: bool = False):
    run_dir = tmp_path / "run"
    shutil.copytree(finished, run_dir)
    if unfinished:  # as if killed after its last checkpoint
        (run_dir / "summary.json").unlink()
    return run_dir


def _params(run_dir, fill=None):
    """summary.json's parameters cut to 3, or every one set to `fill`."""
    path = run_dir / "summary.json"
    value = json.loads(path.read_text())
    value["params"] = value["params"][:3] if fill is None else [fill] * len(value["params"])
    path.write_text(json.dumps(value))


DAMAGES = {
    "config.yaml unparsable": lambda d: (d / "config.yaml").write_text("a: [b\n"),
    "summary.json unparsable": lambda d: (d / "summary.json").write_text("{bad"),
    "summary params too short": _params,
    "summary params NaN": lambda d: _params(d, fill=math.nan),
    "checkpoint unreadable": lambda d: ((d / "summary.json").unlink(),
                                        (d / "checkpoint.pt").write_text("garbage")),
    "checkpoint of another layout": lambda d: ((d / "summary.json").unlink(),
                                               torch.save({"x": 1}, d / "checkpoint.pt")),
}  # fmt: skip
EVALUATE_NAMES = {
    "config.yaml unparsable": "config.yaml is damaged: it does not parse as a config",
    "summary.json unparsable": "summary.json is damaged: it does not parse as JSON",
    "summary params too short": "its parameters have length 3, but its config's policy has 6",
    "summary params NaN": "its parameters are not a vector of finite numbers",
    "checkpoint unreadable": "checkpoint.pt is damaged and cannot be read",
    "checkpoint of another layout": "no identity, iteration, params, last_row",
}


@pytest.mark.parametrize("damage", sorted(DAMAGES))
def test_evaluate_names_the_damaged_file(finished, tmp_path, capsys, damage):
    run_dir = copy_of(finished, tmp_path)
    DAMAGES[damage](run_dir)
    err = refused(capsys, cli.main(["evaluate", str(run_dir)]), EVALUATE_NAMES[damage])
    assert "resumed" not in err


@pytest.mark.parametrize(
    "args, named",
    [
        (["evaluate", "{tmp}/missing"], "missing does not exist or is not a directory"),
        (["evaluate", "{run}", "--seed", str(2**70)], "is not a seed"),
        (["evaluate", "{run}", "--episodes", "2000"], "env.name=tabular is evaluated exactly"),
        (["evaluate", "{run}", "--json", "{tmp}"], "is a directory, not a file to write"),
        (["evaluate", "{run}", "--json", "/proc/no/e.json"], "cannot be written"),
        (["export", "{run}", "--csv", "{tmp}"], "is a directory, not a file to write"),
        (["export", "{run}", "--csv", "/proc/no/x.csv"], "cannot be written"),
        (["export", "{tmp}/missing", "--csv", "{tmp}/x.csv"], "does not exist"),
        (["resume", "{run}", "iterations=abc"], "iterations='abc' is invalid"),
        (["resume", "{run}", "iterations"], "'iterations' is not key=value"),
        (["resume", "{tmp}/missing"], "missing does not exist"),
    ],
)
def test_the_run_directory_commands_name_a_bad_argument(finished, tmp_path, capsys, args, named):
    run_dir = copy_of(finished, tmp_path)
    args = [a.replace("{run}", str(run_dir)).replace("{tmp}", str(tmp_path)) for a in args]
    refused(capsys, cli.main(args), named)


def test_export_names_a_garbage_history_line(finished, tmp_path, capsys):
    run_dir = copy_of(finished, tmp_path)
    lines = (run_dir / "history.jsonl").read_text().splitlines()
    (run_dir / "history.jsonl").write_text("\n".join([lines[0], "garbage", *lines[2:]]) + "\n")
    code = cli.main(["export", str(run_dir), "--csv", str(tmp_path / "out.csv")])
    refused(capsys, code, "line 2 of", "is not a history row ('garbage')")


def _cut(path, keep):
    path.write_text("".join(line + "\n" for line in path.read_text().splitlines()[:keep]))


HISTORY_DAMAGES = {
    "cut to 2 lines": (lambda p: _cut(p, 2), "ends at iteration 1 but the checkpoint is at 3"),
    "a garbage middle line": (
        lambda p: p.write_text(p.read_text().replace(p.read_text().splitlines()[1], "garbage")),
        "line 2 of",
    ),
    "a row out of order": (
        lambda p: p.write_text("\n".join(reversed(p.read_text().splitlines())) + "\n"),
        "is not the row of iteration 0",
    ),
    "deleted": (lambda p: p.unlink(), "is missing, so its rows 0-2 are lost"),
}


@pytest.mark.parametrize("damage", sorted(HISTORY_DAMAGES))
def test_a_resume_refuses_a_history_that_lost_rows_and_changes_nothing(
    finished, tmp_path, capsys, damage
):
    run_dir = copy_of(finished, tmp_path, unfinished=True)
    change, named = HISTORY_DAMAGES[damage]
    change(run_dir / "history.jsonl")
    before = {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()}
    refused(
        capsys, cli.main(["resume", str(run_dir), "iterations=5"]), named, "nothing was changed"
    )
    assert {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()} == before
