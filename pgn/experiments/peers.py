"""The peers pgn is measured against (pgn.experiments.compare): sb3-contrib's TRPO and
Stable-Baselines3's PPO, at their library defaults ("TRPO", "PPO") or at the RL zoo's tuned
preset of the environment ("TRPO (zoo)", "PPO (zoo)", pgn.experiments.zoo), saved with their
learning curve and the code that trained them, so that a killed comparison never trains one
twice, and saved while they train, so that a killed one resumes.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import torch

from pgn.trainer.provenance import code, codes


def _peers():
    try:
        from sb3_contrib import TRPO
        from stable_baselines3 import PPO
        from stable_baselines3.common.callbacks import BaseCallback
    except ImportError:
        raise SystemExit(
            "compare: TRPO and PPO need stable-baselines3 and sb3-contrib: run `make compare`, "
            "which installs them in .venv-compare, or pass --methods without them"
        ) from None
    return {"TRPO": TRPO, "PPO": PPO}, BaseCallback


ZOO = " (zoo)"  # "TRPO (zoo)": trained with the zoo's tuned preset (pgn.experiments.zoo)


def peer_names() -> tuple[str, ...]:
    return ("TRPO", "PPO", f"TRPO{ZOO}", f"PPO{ZOO}")


def _vector(name: str, env_id: str, seed: int):
    """The training vector of `name`: the id itself at the library's defaults, else the zoo
    preset's n_envs sub-environments (make_vec_env), unnormalised; and the preset or None."""
    base = name.removesuffix(ZOO)
    if base == name:
        return env_id, None
    from stable_baselines3.common.env_util import make_vec_env

    from pgn.experiments import zoo

    preset = zoo.preset(base.lower(), env_id)
    return make_vec_env(env_id, n_envs=preset.n_envs, seed=seed), preset


def _model(name: str, env_id: str, seed: int, algorithms: dict):
    """A new model of `name`: at its library defaults, or with its zoo preset as the zoo runs
    it (make_vec_env with n_envs, VecNormalize, policy_kwargs, schedules)."""
    from stable_baselines3.common.vec_env import VecNormalize

    from pgn.experiments import zoo

    env, preset = _vector(name, env_id, seed)
    algorithm = algorithms[name.removesuffix(ZOO)]
    if preset is None:
        return algorithm("MlpPolicy", env, seed=seed, device="cpu", verbose=0)
    if preset.normalize is not None:
        env = VecNormalize(env, **preset.normalize)
    keywords = zoo.policy_keywords(preset.policy_kwargs) or None
    return algorithm(
        preset.policy,
        env,
        seed=seed,
        device="cpu",
        verbose=0,
        policy_kwargs=keywords,
        **zoo.schedules(preset.arguments),
    )


def _resumed(name: str, env_id: str, seed: int, run_dir: Path, algorithms: dict):
    """The model of an unfinished run from its last save (partial.zip, its VecNormalize beside
    it), on a vector reset from seed + the steps taken, its global RNGs seeded the same way:
    a function of the seed and the save, not the uninterrupted run bit for bit."""
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    facts = json.loads((run_dir / "partial.json").read_text())
    again = seed + facts["steps"]
    env, _ = _vector(name, env_id, again)
    if isinstance(env, str):  # a peer at its defaults: SB3 made its one sub-environment
        from stable_baselines3.common.env_util import make_vec_env

        env = make_vec_env(env_id, n_envs=1, seed=again)
    if (run_dir / "partial-vecnormalize.pkl").exists():
        env = VecNormalize.load(str(run_dir / "partial-vecnormalize.pkl"), env)
    set_random_seed(again)
    model = algorithms[name.removesuffix(ZOO)].load(run_dir / "partial.zip", env=env, device="cpu")
    return model, facts


def _save(model, run_dir: Path, stem: str, facts: dict) -> None:
    """The model as STEM.zip, its VecNormalize as STEM-vecnormalize.pkl (or vecnormalize.pkl
    for the finished model), and `facts` as STEM.json written last, atomically: a save whose
    json exists is whole."""
    normalize = model.get_vec_normalize_env()
    if normalize is not None:
        normalize.save(
            str(run_dir / ("vecnormalize.pkl" if stem == "model" else f"{stem}-vecnormalize.pkl"))
        )
    model.save(run_dir / f"{stem}.zip")
    record = run_dir / ("run.json" if stem == "model" else f"{stem}.json")
    temporary = record.with_name(record.name + ".tmp")
    temporary.write_text(json.dumps(facts))
    temporary.replace(record)


def _reads(model, env_id: str, run_dir: Path):
    """observations (N, ...) numpy -> what the model's policy reads: through its saved
    VecNormalize's observation moments, frozen, where it trained with one."""
    saved = run_dir / "vecnormalize.pkl"
    if not saved.exists():
        return lambda observation: observation
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    frozen = VecNormalize.load(str(saved), make_vec_env(env_id, n_envs=1))
    frozen.training, frozen.norm_reward = False, False
    return frozen.normalize_obs


SAVE_EVERY = 100_000  # steps between an unfinished peer's saves


def peer_run(name: str, env_id: str, seed: int, budget: int, run_dir: Path):
    """TRPO or PPO at its defaults or its zoo preset, trained for `budget` steps, saved every
    SAVE_EVERY steps and resumed from its last save if killed (_resumed); the finished model is
    saved with its curve, its VecNormalize and the code that trained it, so never re-trained:
    (observations -> sampled actions, {steps, seconds, curve, commit, dirty, resumed_at})."""
    algorithms, callback = _peers()

    class Episodes(callback):
        """Each training episode's (environment steps so far, undiscounted return) as it ends,
        and a save of the run at the first rollout's end SAVE_EVERY steps after the last."""

        def __init__(self, facts: dict):
            super().__init__()
            self.facts, self.begun = facts, time.perf_counter()
            self.saved_at = facts["steps"]

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "episode" in info:
                    self.facts["curve"].append((self.num_timesteps, float(info["episode"]["r"])))
            return True

        def _on_rollout_end(self) -> None:  # whole rollouts: a resumed run ends where it would
            due = self.num_timesteps - self.saved_at >= SAVE_EVERY
            if due and self.num_timesteps < budget:
                _save(self.model, run_dir, "partial", self.progress())
                self.saved_at = self.num_timesteps

        def progress(self) -> dict:
            seconds = self.facts["seconds"] + time.perf_counter() - self.begun
            return {**self.facts, "steps": int(self.num_timesteps), "seconds": seconds}

    base = name.removesuffix(ZOO)
    if (run_dir / "model.zip").exists() and (run_dir / "run.json").exists():
        model = algorithms[base].load(run_dir / "model.zip", device="cpu")
        facts = json.loads((run_dir / "run.json").read_text())
    else:
        run_dir.mkdir(parents=True, exist_ok=True)
        facts = {"steps": 0, "seconds": 0.0, "curve": [], "resumed_at": []}
        if (run_dir / "partial.json").exists():
            model, facts = _resumed(name, env_id, seed, run_dir, algorithms)
            facts["resumed_at"].append(facts["steps"])
        else:
            model = _model(name, env_id, seed, algorithms)
        episodes = Episodes(facts)
        model.learn(
            total_timesteps=budget - facts["steps"],
            callback=episodes,
            reset_num_timesteps=not facts["steps"],
        )
        facts = {**episodes.progress(), **code()}
        _save(model, run_dir, "model", facts)
    reads = _reads(model, env_id, run_dir)

    def act(observation):
        seen = reads(observation.numpy()).astype(np.float32)
        actions, _ = model.predict(seen, deterministic=False)
        return torch.as_tensor(actions)

    return act, facts


def trained_by(run_dir: Path, facts: dict) -> dict:
    """The code that trained a run ({commit, dirty, commits}, pgn.trainer.provenance): a pgn
    run's from its provenance.json (every invocation, resumes included), a peer's from its
    run.json (absent from peers trained before it was recorded: {})."""
    written = run_dir / "provenance.json"
    if written.exists():
        return codes(json.loads(written.read_text()))
    if "commit" not in facts:
        return {}
    return {"commit": facts["commit"], "dirty": facts["dirty"], "commits": [facts["commit"]]}
