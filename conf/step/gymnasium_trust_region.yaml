# env=gymnasium's step: TRPO's trust region (step=trust_region) at TRPO's own radius, 0.01 of the
# mean per-state KL (averaged over a Gaussian's action dimensions, env.action_kl, as TRPO's).
# Earlier it was 0.03, chosen for the estimator before its parity with TRPO from {0.003, 0.01,
# 0.03}, the grid's edge (docs/results/gymnasium_max_kl.md); that choice was not made again on
# the new estimator, so pgn takes the peer's published default (docs/own-problem.md).
defaults:
  - trust_region
  - _self_
max_kl: 0.01
