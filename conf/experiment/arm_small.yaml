# @package _global_
# The arm experiment (supplement 6.7) at a small scale. Instances are rows of the seed matrices:
# rows 0..7 are evaluated, rows 8..9 (seeds.tuning = 2) tune each gradient optimiser's (line
# search, first trial) pair, as the paper kept "the best combination" per algorithm. Exact
# statistics; EM takes its closed-form M-step (step=fixed). `make reproduce` runs each job's
# instances side by side (seeds.lanes), and prints:
#   tuning:     pgn -m experiment=arm_small optimiser=O step.method=halving,...,wolfe
#                   step.initialisation=double,quadratic seeds.repetition=8 seeds.lanes=2
#   evaluation: pgn -m experiment=arm_small optimiser=O step.method=M step.initialisation=I
#                   env.noise=learned,fixed,two_phase seeds.repetition=0 seeds.lanes=8
defaults:
  - override /env: arm
  - override /step: wolfe
name: arm_small
iterations: 500
seeds:
  n_experiments: 10
  tuning: 2
sweeps:
  tuning_iterations: 500  # the tuning runs' length
  # the optimisers tuned and evaluated with a line search (EM takes its M-step)
  optimisers: [steepest, natural, approximate_newton, diagonal_newton, newton, gauss_newton,
               diagonal_gauss_newton]
