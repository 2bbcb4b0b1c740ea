# Approximate Newton by CG for a network policy: (-H2_GN + 0.1 I) p = grad U with H2's
# Gauss-Newton part (-H2_GN >= 0 for non-negative weights whatever the network, for a
# categorical head and a Gaussian's means; curvature: full keeps the network's term, which left
# -H2 indefinite on 9-12% of Acrobot's directions), scaled to the Fisher's size (env.h2_scale),
# in at most 15 curvature products: TRPO's solver, damping and products
# (docs/trpo-parity.md); env=gymnasium's default (docs/own-problem.md, "Actor-critic").
defaults:
  - approximate_newton_cg
  - _self_
cg_iterations: 15
cg_damping: 0.1
curvature: gauss_newton
