# @package _global_
# The arm experiment (supplement 6.7) at the paper's scale: 100 evaluated instances (rows
# 0..99), 10 tuning instances (rows 100..109), up to 10,000 iterations with minFunc's tolerances
# at 0 (the supplement's: a run ends when its line search can no longer move w). Run as arm_small
# (`make reproduce SCALE=paper`, or `python -m pgn.experiments.reproduce --scale paper --only
# arm`), with each job's 100 (or 10) instances side by side in one process (seeds.lanes).
# Departures from the paper's protocol, for the 2-hour budget of 2 cores (README):
#   - tuning runs are 500 iterations long, as arm_small's (the pairs that reach 99% there do
#     so within 50-250 iterations; the others stay below 1e-3 of the best whatever their length);
#   - the Gauss-Newton methods (pgn's additions) run at the small scale only: their H1' is an
#     O(H^2) torch pass per instance, 10 ms an iteration;
#   - histories are compact (the objective, step and time per iteration, no parameters),
#     checkpoints every 100 iterations, no TensorBoard events: 3,000 runs of 10,000 iterations;
#   - patience 100 with a tolerance of 1e-9: a run whose U has not risen by more than 1e-9 of
#     itself for 100 iterations in a row stops. Without it, 89 of natural gradient's 100
#     instances were on course to spend 10,000 iterations of 27 evaluations each at their flat
#     start, and converged Newton and diagonal runs went on gaining ulps at full cost: about 6
#     of the run's 8 hours on 2 cores. Measured on the 2026-12-15 run without it (up to 10,000
#     iterations; natural gradient's first 1,733-2,609): it would have stopped up to 76 of a
#     protocol's 100 Newton or diagonal runs early, changing none's final U by more than 7e-7
#     of it and none's own 99% crossing; no natural-gradient U rose after 42 flat iterations by
#     more than 1 ulp (6e-15).
defaults:
  - override /env: arm
  - override /step: wolfe
name: arm_paper
iterations: 10000
seeds:
  n_experiments: 110
  tuning: 10
history: compact
checkpoint_every: 100
patience: 100
patience_tolerance: 1.0e-9
tensorboard: false
sweeps:
  tuning_iterations: 500
  optimisers: [steepest, natural, approximate_newton, diagonal_newton, newton]
