# experiment=tetris_claim's shorter step-size set (issue 8, item 3).
defaults:
  - step_set
  - _self_
candidates: [0.5, 2.0, 8.0, 32.0, 128.0]
