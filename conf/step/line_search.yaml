# A line search on a deterministic objective: method halving | interpolation | wolfe; first trial
# step `double` (twice the previous) or `quadratic` (from the previous value).
name: line_search
method: halving
initialisation: double
initial: 1.0
c1: 1.0e-4
c2: 0.9
