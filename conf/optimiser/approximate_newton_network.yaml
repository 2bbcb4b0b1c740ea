# Approximate Newton by CG for a network policy: (-H2) p = grad U in at most 10 curvature
# products, damped by 0.1 x the curvature along grad U (TRPO's solver takes 10-15 products with
# damping 0.1); env=gymnasium's default. curvature: gauss_newton drops the network's term.
defaults:
  - approximate_newton_cg
  - _self_
cg_iterations: 10
cg_damping: 0.1
