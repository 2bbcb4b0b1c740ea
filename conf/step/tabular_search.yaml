# experiment=tabular_compare's line search: it doubles the previous step without minFunc's bound
# of 1 (the arm's protocol keeps the bound), since Gibbs policies need steps far above 1 as they
# turn greedy.
defaults:
  - line_search
  - _self_
first_trial_max: null
