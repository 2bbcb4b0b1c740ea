"""The `pgn` command: a Hydra app around pgn.train.

pgn                                          one run with conf/config.yaml's defaults
pgn optimiser=natural step=line_search       choose config-group options
pgn -m optimiser=steepest,natural seeds.repetition=0,1 hydra/launcher=joblib
pgn hydra.run.dir=runs/x resume=true         continue a killed run
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from pgn.config import Config, RunError
from pgn.train import train

CONFIG_DIR = str(Path(__file__).resolve().parent.parent / "conf")  # top-level conf/ of the checkout
ConfigStore.instance().store(name="base_config", node=Config)


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="config")
def _app(cfg: DictConfig) -> float | None:
    try:
        summary = train(cfg, Path(HydraConfig.get().runtime.output_dir))
    except RunError as error:
        print(f"pgn: {error}", file=sys.stderr)
        raise SystemExit(2) from None
    return summary["objective"]


def main() -> None:
    _app()
