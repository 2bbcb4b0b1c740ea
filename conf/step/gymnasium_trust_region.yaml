# env=gymnasium's step: TRPO's trust region (step=trust_region) with its radius, of the mean
# per-state KL, chosen for pgn's actor-critic estimator: 0.03 from {0.003, 0.01, 0.03} on seeds
# 1000-1001, which make compare does not use (pgn.experiments.max_kl,
# docs/results/gymnasium_max_kl.md). step=trust_region keeps TRPO's own 0.01.
defaults:
  - trust_region
  - _self_
max_kl: 0.03
