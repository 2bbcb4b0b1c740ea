# @package _global_
# The nonlinear system (supplement 6.8) at a small scale: 50 trajectories of 80 steps per
# iteration, w0 ~ U[0, 60] x [-8, 0] per repetition (shared by every optimiser). pgn.experiments.reproduce
# sweeps the supplement's step-size grids on the tuning rows, then runs each optimiser at its best
# scale on the others:
#   pgn -m experiment=nonlinear_small optimiser=approximate_newton,gauss_newton step=linear_anneal \
#       step.alpha=1,6,12,18,24 'seeds.repetition=range(50,60)'
#   pgn -m experiment=nonlinear_small optimiser=steepest,natural step=inverse_sqrt \
#       step.alpha=0.0001,0.001,0.01,0.1,1,2,4 'seeds.repetition=range(50,60)'
#   pgn -m experiment=nonlinear_small optimiser=O step=RULE step.alpha=BEST 'seeds.repetition=range(0,50)'
#   pgn -m experiment=nonlinear_small optimiser=em step=fixed 'seeds.repetition=range(0,50)'
# The number of iterations and repetitions is not stated in the paper (our choice): 50 evaluated
# repetitions and 10 tuning ones, so that choosing alpha does not favour an optimiser (issue 9).
defaults:
  - override /env: nonlinear
name: nonlinear_small
iterations: 40
seeds:
  n_experiments: 60
  tuning: 10  # rows 50..59 choose each optimiser's scale; rows 0..49 compare
# A best scale on a grid's edge grows that grid past it (x2 above, /2 below, at most 3 times a
# side, every optimiser alike: pgn.experiments.sweeps.extended), until the best lies inside.
sweeps:  # supplement 6.8's grids: each optimiser's step rule and scales (pgn.experiments.reproduce)
  approximate_newton: {step: linear_anneal, alpha: [1, 6, 12, 18, 24]}
  gauss_newton: {step: linear_anneal, alpha: [1, 6, 12, 18, 24]}
  steepest: {step: inverse_sqrt, alpha: [0.0001, 0.001, 0.01, 0.1, 1, 2, 4]}
  natural: {step: inverse_sqrt, alpha: [0.0001, 0.001, 0.01, 0.1, 1, 2, 4]}
hydra:
  sweeper:
    params:
      seeds.repetition: range(0,${seeds.n_experiments})
