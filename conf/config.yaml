# pgn's primary config. Every key is typed and documented in pgn/config.py (Config).
defaults:
  - base_config
  - env: tabular
  - optimiser: approximate_newton
  - step: line_search
  - seeds: default
  - _self_
  - experiment: null  # a preset of conf/experiment/, applied last

name: single
iterations: 20
threads: 1
resume: false
progress: true
tensorboard: true

hydra:
  run:
    dir: runs/${name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: runs/${name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${optimiser.name}/${step.name}/rep${seeds.repetition}
  job:
    chdir: false
