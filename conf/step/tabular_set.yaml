# experiment=tabular_compare's step-size set, for its forward-sampled estimates.
defaults:
  - step_set
  - _self_
candidates: [0.03, 0.1, 0.3, 1.0, 3.0]
