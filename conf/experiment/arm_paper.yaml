# @package _global_
# The arm experiment (supplement 6.7) at the paper's scale: 100 evaluated instances (rows
# 0..99), 10 tuning instances (rows 100..109), up to 10,000 iterations with minFunc's tolerances
# at 0 (a run ends early only when its line search can no longer move w). Run as arm_small
# (`make reproduce SCALE=paper`, or `python -m pgn.experiments.reproduce --scale paper --only
# arm`), with each job's 100 (or 10) instances side by side in one process (seeds.lanes).
# Departures from the paper's protocol, for the 2-hour budget of 2 cores (README):
#   - tuning runs are 500 iterations long, as arm_small's (the pairs that reach 99% there do
#     so within 50-250 iterations; the others stay below 1e-3 of the best whatever their length);
#   - the Gauss-Newton methods (pgn's additions) run at the small scale only: their H1' is an
#     O(H^2) torch pass per instance, 10 ms an iteration;
#   - histories are compact (the objective, step and time per iteration, no parameters),
#     checkpoints every 100 iterations, no TensorBoard events: 3,000 runs of 10,000 iterations.
defaults:
  - override /env: arm
  - override /step: line_search
name: arm_paper
iterations: 10000
step:
  method: wolfe
  initialisation: double
seeds:
  n_experiments: 110
  tuning: 10
history: compact
checkpoint_every: 100
tensorboard: false
sweeps:
  tuning_iterations: 500
  optimisers: [steepest, natural, approximate_newton, diagonal_newton, newton]
