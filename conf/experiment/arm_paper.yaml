# @package _global_
# The arm experiment (supplement 6.7) at the paper's scale: 100 evaluated instances (rows
# 0..99), 10 tuning instances (rows 100..109), up to 10,000 iterations with minFunc's tolerances
# at 0 (a run ends early only when its line search can no longer move w). Run as arm_small.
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
