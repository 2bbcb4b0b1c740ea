# @package _global_
# The paper's Tetris protocol (supplement 6.6): per iteration a direction from 1000 games
# (Algorithm 1, s* = the empty board), normalised to unit length, then 1000 games for each step
# size of the set, all with one line-search seed shared by step sizes and optimisers; the best
# mean lines per game wins. Iterations and repetitions are not stated in the paper (our choice).
#   pgn -m experiment=tetris_paper \
#       optimiser=steepest,natural,diagonal_newton,approximate_newton hydra/launcher=joblib
defaults:
  - override /env: tetris
  - override /step: tetris_set
name: tetris_paper
iterations: 30
env:
  direction_games: 1000
  evaluation_games: 1000
  final_games: 10000
seeds:
  n_experiments: 5
hydra:
  sweeper:
    params:
      seeds.repetition: range(0,${seeds.n_experiments})
