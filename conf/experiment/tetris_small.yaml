# @package _global_
# The Tetris protocol of tetris_paper with fewer games and iterations (make reproduce).
defaults:
  - override /env: tetris
  - override /step: tetris_set
name: tetris_small
iterations: 12
env:
  direction_games: 200
  evaluation_games: 200
  final_games: 1000
seeds:
  n_experiments: 3
hydra:
  sweeper:
    params:
      seeds.repetition: range(0,${seeds.n_experiments})
