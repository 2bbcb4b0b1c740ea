# pgn's primary config. Every key is typed and documented in pgn/trainer/config.py (Config).
defaults:
  - base_config
  # optimiser, step and policy before env, so that an environment's preset may choose them
  # (conf/env/gymnasium.yaml); the command line still overrides it
  - optimiser: approximate_newton
  - step: line_search
  - policy: mlp
  - env: tabular
  - seeds: default
  - _self_
  - experiment: null  # a preset of conf/experiment/, applied last
  # a run's record is pgn's own (config.yaml, provenance.json): Hydra writes no .hydra/ or log
  # file, so a second run refused by a live run's lock leaves that run's directory untouched
  - override hydra/job_logging: none

name: single
iterations: 20
threads: 1
resume: false
progress: true
tensorboard: true
checkpoint_every: 1
history: full
patience: null
patience_tolerance: 0.0
samples_budget: null

hydra:
  callbacks:
    sweep_progress:  # one bar for a whole multirun; its jobs draw none (pgn/trainer/sweep_progress.py)
      _target_: pgn.trainer.sweep_progress.SweepProgress
  output_subdir: null
  run:  # the process id (pgn.trainer.cli registers pgn.pid) tells runs started in one second apart
    dir: runs/${name}/${now:%Y-%m-%d_%H-%M-%S}_${pgn.pid:}
  sweep:
    dir: runs/${name}/${now:%Y-%m-%d_%H-%M-%S}_${pgn.pid:}
    # one directory level per overridden key (swept or fixed), so that every job of a sweep has
    # its own directory whatever is swept; keys that may differ between a run and its resumption
    # are left out (pgn.trainer.config.unnamed_keys)
    subdir: ${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:
        kv_sep: "="
        item_sep: /
        exclude_keys: ${pgn.unnamed_keys:}
