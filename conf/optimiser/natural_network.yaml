# Natural gradient by CG with approximate_newton_network's solver: G p = grad U, 10 products,
# damping 0.1 (TRPO's direction).
defaults:
  - natural_cg
  - _self_
cg_iterations: 10
cg_damping: 0.1
