# @package _global_
# Every optimiser on random tabular MDPs (one per repetition), with exact statistics and a line
# search, or with forward-sampled estimates and a step-size set (common random numbers). EM takes
# its whole M-step (step=fixed). pgn.experiments.reproduce runs the four sweeps this needs; by hand:
#   pgn -m experiment=tabular_compare env.estimator=exact step=tabular_search \
#       optimiser=steepest,natural,approximate_newton,diagonal_newton,newton
#   pgn -m experiment=tabular_compare env.estimator=exact step=fixed optimiser=em
defaults:
  - override /step: tabular_search  # and step=tabular_set for forward-sampled estimates
name: tabular_compare
iterations: 25
env:
  n_states: 12
  n_actions: 4
  n_features: 6
  gamma: 0.9
  horizon: 60
  n_trajectories: 100
  evaluation_trajectories: 200
seeds:
  n_experiments: 8
hydra:
  sweeper:
    params:
      seeds.repetition: range(0,${seeds.n_experiments})
