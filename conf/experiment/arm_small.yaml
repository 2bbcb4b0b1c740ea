# @package _global_
# The arm experiment (supplement 6.7) at a small scale: R random instances (one per repetition),
# every optimiser from the same initial policy on each; exact statistics; a line search on the
# exact U for the gradient methods (interpolation, first trial twice the previous step), EM's
# closed-form M-step (step=fixed). pgn.reproduce runs:
#   pgn -m experiment=arm_small optimiser=steepest,natural,approximate_newton,diagonal_newton,newton
#   pgn -m experiment=arm_small optimiser=em step=fixed
defaults:
  - override /env: arm
  - override /step: line_search
name: arm_small
iterations: 400
step:
  method: interpolation
  initialisation: double
seeds:
  n_experiments: 4
hydra:
  sweep:
    subdir: ${optimiser.name}/rep${seeds.repetition}
  sweeper:
    params:
      seeds.repetition: range(0,${seeds.n_experiments})
