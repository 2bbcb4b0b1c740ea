# The arm's default line search (experiment=arm_small, arm_paper): strong Wolfe conditions, cubic
# extrapolation and zoom, the first trial double the previous step (pgn/steps/line_search.py).
defaults:
  - line_search
  - _self_
method: wolfe
initialisation: double
