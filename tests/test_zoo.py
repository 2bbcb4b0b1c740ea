"""rl-baselines3-zoo's presets (pgn.experiments.zoo): each loads exactly its source's entry, and
pgn's side takes the TRPO preset's settings back to TRPO's arguments."""

import hashlib
import json
from pathlib import Path

import pytest
import torch
import yaml

from pgn.experiments import zoo
from pgn.experiments.trpo_recorded import TRPO_DEFAULTS, trpo_arguments
from pgn.trainer.cli import compose

SOURCES = Path(__file__).parent / "data" / "zoo"  # the zoo's files at the presets' commit


def blob(path: Path) -> str:
    content = path.read_bytes()
    return hashlib.sha1(b"blob %d\0" % len(content) + content).hexdigest()


@pytest.mark.parametrize("algorithm", zoo.ALGORITHMS)
def test_every_preset_is_its_source_entry_exactly(algorithm):
    """The zoo's own file (its git blob as the preset records it), read by YAML (anchors
    merged, !!float tags): each preset's keys and values are its `entry`'s."""
    table = zoo.entries(algorithm)
    source = SOURCES / f"{algorithm}.yml"
    assert blob(source) == table["source"]["blob"]
    theirs = yaml.safe_load(source.read_text())
    for env_id, ours in table.items():
        if env_id == "source":
            continue
        ours = dict(ours)
        assert ours.pop("entry") in theirs
        assert ours == theirs[table[env_id]["entry"]], env_id
    assert {"Hopper-v5", "Walker2d-v5", "HalfCheetah-v5", "Pendulum-v1"} <= set(table)


def test_a_preset_reads_as_the_zoo_reads_it():
    hopper = zoo.preset("ppo", "Hopper-v5")
    assert hopper.normalize == {"gamma": 0.999} and hopper.n_envs == 1
    assert hopper.source["entry"] == "Hopper-v4" and hopper.source["file"] == "hyperparams/ppo.yml"
    keywords = zoo.policy_keywords(hopper.policy_kwargs)
    assert keywords == {"log_std_init": -2, "ortho_init": False, "activation_fn": torch.nn.ReLU,
                        "net_arch": {"pi": [256, 256], "vf": [256, 256]}}  # fmt: skip
    schedule = zoo.schedules({"learning_rate": "lin_2.5e-4", "n_steps": 8})
    assert schedule["learning_rate"](0.5) == 1.25e-4 and schedule["n_steps"] == 8
    assert zoo.normalisation("{'norm_obs': True, 'norm_reward': False}", 0.9) == {
        "norm_obs": True, "norm_reward": False, "gamma": 0.9}  # fmt: skip
    with pytest.raises(ValueError, match="no trpo preset for 'Nope-v0'; presets: "):
        zoo.preset("trpo", "Nope-v0")
    with pytest.raises(ValueError, match=r"policy_kwargs .dict\(x=nn.os\). is not literals"):
        zoo.policy_keywords("dict(x=nn.os)")


@pytest.mark.parametrize("env_id", ["Hopper-v5", "Walker2d-v5", "HalfCheetah-v5"])
def test_pgn_takes_the_trpo_preset_back_to_trpos_own_arguments(env_id):
    """pgn's config from a preset maps (TRPO_KEYS) to exactly the preset's arguments, TRPO's
    defaults where it is silent; VecNormalize's observations and rewards both."""
    trpo = zoo.preset("trpo", env_id)
    cfg = compose("env=gymnasium", f"env.id={env_id}", *zoo.pgn_overrides(trpo))
    expected = {**TRPO_DEFAULTS, **trpo.arguments, "n_envs": trpo.n_envs}
    expected.pop("sub_sampling_factor")
    assert trpo_arguments(cfg) == expected
    assert cfg.env.norm_obs and cfg.env.norm_reward and cfg.step.damping == trpo.arguments[
        "cg_damping"]  # fmt: skip
    assert (cfg.env.episodes, cfg.policy.init, cfg.env.critic_init) == ("continue",) + (
        "orthogonal",
    ) * 2


def test_a_preset_pgn_cannot_follow_is_refused_by_name():
    with pytest.raises(ValueError, match="Pendulum-v1's TRPO preset: .*'use_sde': True"):
        zoo.pgn_overrides(zoo.preset("trpo", "Pendulum-v1"))
    with pytest.raises(ValueError, match="not ppo's"):
        zoo.pgn_overrides(zoo.preset("ppo", "Hopper-v5"))


def test_trpos_defaults_are_sb3_contribs():
    import inspect

    TRPO = pytest.importorskip("sb3_contrib").TRPO
    signature = inspect.signature(TRPO.__init__).parameters
    assert {k: v for k, v in TRPO_DEFAULTS.items() if k != "n_envs"} == {
        k: signature[k].default for k in TRPO_DEFAULTS if k != "n_envs"}  # fmt: skip


def test_a_zoo_peer_trains_as_the_zoo_trains_it_and_acts_through_its_frozen_vecnormalize(
    tmp_path,
):
    """TRPO (zoo) on Hopper-v5: 2 sub-environments, VecNormalize saved beside the model; the
    actor reads observations through its moments, which acting leaves alone."""
    pytest.importorskip("sb3_contrib")
    import numpy as np
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    from pgn.experiments.peers import peer_run

    act, facts = peer_run("TRPO (zoo)", "Hopper-v5", 0, 2048, tmp_path)
    from pgn.trainer.provenance import code

    assert facts["steps"] == 2048 and facts["commit"] == code()["commit"]  # None outside git
    saved = VecNormalize.load(str(tmp_path / "vecnormalize.pkl"), make_vec_env("Hopper-v5"))
    assert saved.norm_obs and saved.norm_reward and saved.obs_rms.count > 2048
    observation = torch.zeros(3, 11, dtype=torch.float64)
    first = act(observation)
    again, _ = peer_run("TRPO (zoo)", "Hopper-v5", 0, 2048, tmp_path)  # loaded, not re-trained
    assert first.shape == (3, 3) and again(observation).shape == (3, 3)
    reloaded = VecNormalize.load(str(tmp_path / "vecnormalize.pkl"), make_vec_env("Hopper-v5"))
    np.testing.assert_array_equal(reloaded.obs_rms.mean, saved.obs_rms.mean)


def test_compares_zoo_methods_take_the_environments_trpo_preset():
    from pgn.experiments import compare

    overrides = compare.pgn_overrides("approximate_newton, zoo TRPO preset", "HalfCheetah-v5")
    assert overrides[0] == "optimiser=approximate_newton_network"
    assert "step.max_kl=0.04" in overrides
    assert compare.pgn_overrides("natural, zoo TRPO preset") == ["optimiser=natural_network"]
    assert {"TRPO (zoo)", "PPO (zoo)"} <= set(compare.PEERS)


def test_a_killed_peer_resumes_from_its_last_save(tmp_path, monkeypatch):
    """Saved at a rollout's end every 2,048 steps and killed right after its first save, the run
    goes on from that save to the budget, and says where it resumed."""
    pytest.importorskip("sb3_contrib")
    from pgn.experiments import peers

    class Killed(Exception):
        pass

    original = peers._save

    def dying(model, run_dir, stem, facts):
        original(model, run_dir, stem, facts)
        if stem == "partial":
            raise Killed

    monkeypatch.setattr(peers, "SAVE_EVERY", 2048)
    monkeypatch.setattr(peers, "_save", dying)
    with pytest.raises(Killed):
        peers.peer_run("TRPO (zoo)", "Hopper-v5", 1, 4096, tmp_path)
    monkeypatch.setattr(peers, "_save", original)
    saved = json.loads((tmp_path / "partial.json").read_text())
    assert saved["steps"] == 2048 and not (tmp_path / "model.zip").exists()
    _, resumed = peers.peer_run("TRPO (zoo)", "Hopper-v5", 1, 4096, tmp_path)
    assert resumed["steps"] == 4096 and resumed["resumed_at"] == [2048]
    assert resumed["curve"][: len(saved["curve"])] == [list(p) for p in saved["curve"]]
