# Approximate Newton by CG for a network policy: (-H2_GN) p = grad U with H2's Gauss-Newton part
# (-H2_GN >= 0 for non-negative weights whatever the network, for a categorical head and a
# Gaussian's means; curvature: full keeps the
# network's term, which left -H2 indefinite on 9-12% of Acrobot's directions), in at most 10
# curvature products, damped by 0.1 x the curvature along grad U (TRPO's solver takes 10-15
# products with damping 0.1); env=gymnasium's default (docs/own-problem.md, "Actor-critic").
defaults:
  - approximate_newton_cg
  - _self_
cg_iterations: 10
cg_damping: 0.1
curvature: gauss_newton
