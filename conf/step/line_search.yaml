# A line search on a deterministic objective (pgn/steps/line_search.py; minFunc's options,
# supplement 6.7). method: halving | interpolation (quadratic/cubic from values) | cubic (cubic from
# values and slopes) | bisection (strong Wolfe, doubling and bisection) | wolfe (strong Wolfe, cubic
# extrapolation and zoom). First trial: `double` = min(first_trial_max, 2 x the previous step),
# `quadratic` = min(first_trial_max, 2 (U_k - U_k-1) / slope); `initial` on the first iteration.
name: line_search
method: halving
initialisation: double
initial: 1.0
c1: 1.0e-4
c2: 0.9
first_trial_max: 1.0
max_step: null
max_evaluations: 60
