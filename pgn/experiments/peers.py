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


def peer_run(name: str, env_id: str, seed: int, budget: int, run_dir: Path):
    """TRPO or PPO at its defaults, trained for `budget` steps (saved with its curve, so not
    re-trained): (observations -> sampled actions, {steps, seconds, curve})."""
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
    if saved.exists() and record.exists():
        model = algorithms[name].load(saved, device="cpu")
        facts = json.loads(record.read_text())
    else:
        run_dir.mkdir(parents=True, exist_ok=True)
        model = algorithms[name]("MlpPolicy", env_id, seed=seed, device="cpu", verbose=0)
        episodes, begun = Episodes(), time.perf_counter()
        model.learn(total_timesteps=budget, callback=episodes)
        facts = {"steps": int(model.num_timesteps), "seconds": time.perf_counter() - begun,
                 "curve": episodes.curve, **code()}  # fmt: skip
        model.save(saved)
        record.write_text(json.dumps(facts))

    def act(observation):
        actions, _ = model.predict(observation.numpy().astype(np.float32), deterministic=False)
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
