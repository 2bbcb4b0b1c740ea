# @package _global_
# The arm experiment (supplement 6.7) at a small scale. Instances are rows of the seed matrices:
# rows 0..7 are evaluated, rows 8..9 (seeds.tuning = 2) tune each gradient optimiser's (line
# search, first trial) pair, as the paper kept "the best combination" per algorithm. Exact
# statistics; EM takes its closed-form M-step (step=fixed). `make reproduce` runs, and prints:
#   tuning:     pgn -m experiment=arm_small optimiser=O step.method=halving,...,wolfe
#                   step.initialisation=double,quadratic seeds.repetition=8,9
#   evaluation: pgn -m experiment=arm_small optimiser=O step.method=M step.initialisation=I
#                   env.noise=learned,fixed,two_phase seeds.repetition=range(0,8)
defaults:
  - override /env: arm
  - override /step: line_search
name: arm_small
iterations: 500
step:
  method: wolfe
  initialisation: double
seeds:
  n_experiments: 10
  tuning: 2
