# @package _global_
# A Tetris protocol that can separate the optimisers on 2 cores (issue 8, item 3), run and
# reported by `python -m pgn.experiments.tetris_claim` (its docstring: the power calculation).
# Against tetris_paper (kept exactly as the supplement): the same 1,000 games a direction; the
# shorter step set {0.5, 2, 8, 32, 128} scored on 200 games each (the paper: 10 sizes on 1,000);
# every game capped at 2,000 placements, the same for every optimiser (the objective becomes the
# lines of a game's first 2,000 placements, at most 800: a cap binds only on policies that play
# longer); the optimisers compared paired on log(1 + lines per game) at iterations 12 and 30.
#   pgn -m experiment=tetris_claim optimiser=steepest,natural,diagonal_newton,approximate_newton
defaults:
  - override /env: tetris
  - override /step: tetris_claim_set
name: tetris_claim
iterations: 30
env:
  direction_games: 1000
  evaluation_games: 200
  final_games: 1000
  max_placements: 2000
seeds:
  n_experiments: 4
hydra:
  sweeper:
    params:
      seeds.repetition: range(0,${seeds.n_experiments})
