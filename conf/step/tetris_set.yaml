# The paper's Tetris step-size set (supplement 6.6): every size scored on the unit direction with
# one line-search seed, shared by sizes and optimisers (experiment=tetris_paper, tetris_small).
defaults:
  - step_set
  - _self_
candidates: [0.1, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0]
