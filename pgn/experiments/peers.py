"""The peers pgn is measured against (pgn.experiments.compare): sb3-contrib's TRPO and
Stable-Baselines3's PPO, trained with their library defaults and saved with their learning
curve and the code that trained them, so that a killed comparison never trains one twice.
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


def _model(name: str, env_id: str, seed: int, run_dir: Path, algorithms: dict):
    """A new model of `name`: at its library defaults, or with its zoo preset as the zoo runs
    it (make_vec_env with n_envs, VecNormalize, policy_kwargs, schedules)."""
    base = name.removesuffix(ZOO)
    if base == name:
        return algorithms[base]("MlpPolicy", env_id, seed=seed, device="cpu", verbose=0)
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    from pgn.experiments import zoo

    preset = zoo.preset(base.lower(), env_id)
    env = make_vec_env(env_id, n_envs=preset.n_envs, seed=seed)
    if preset.normalize is not None:
        env = VecNormalize(env, **preset.normalize)
    keywords = zoo.policy_keywords(preset.policy_kwargs)
    arguments = zoo.schedules(preset.arguments)
    algorithm = algorithms[base]
    return algorithm(preset.policy, env, seed=seed, device="cpu", verbose=0,
                     policy_kwargs=keywords or None, **arguments)  # fmt: skip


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


def peer_run(name: str, env_id: str, seed: int, budget: int, run_dir: Path):
    """TRPO or PPO at its defaults or its zoo preset, trained for `budget` steps (saved with
    its curve, its VecNormalize and the code that trained it, so not re-trained):
    (observations -> sampled actions, {steps, seconds, curve, commit, dirty})."""
    algorithms, callback = _peers()

    class Episodes(callback):
        """Each training episode's (environment steps so far, undiscounted return) as it ends."""

        def __init__(self):
            super().__init__()
            self.curve = []

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "episode" in info:
                    self.curve.append((self.num_timesteps, float(info["episode"]["r"])))
            return True

    saved, record = run_dir / "model.zip", run_dir / "run.json"
    base = name.removesuffix(ZOO)
    if saved.exists() and record.exists():
        model = algorithms[base].load(saved, device="cpu")
        facts = json.loads(record.read_text())
    else:
        run_dir.mkdir(parents=True, exist_ok=True)
        model = _model(name, env_id, seed, run_dir, algorithms)
        episodes, begun = Episodes(), time.perf_counter()
        model.learn(total_timesteps=budget, callback=episodes)
        facts = {"steps": int(model.num_timesteps), "seconds": time.perf_counter() - begun,
                 "curve": episodes.curve, **code()}  # fmt: skip
        if model.get_vec_normalize_env() is not None:
            model.get_vec_normalize_env().save(str(run_dir / "vecnormalize.pkl"))
        model.save(saved)
        record.write_text(json.dumps(facts))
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
