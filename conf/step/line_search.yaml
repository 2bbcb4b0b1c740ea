# Armijo backtracking by halving; first trial = growth x previous step.
name: line_search
initial: 1.0
growth: 2.0
c1: 1.0e-4
