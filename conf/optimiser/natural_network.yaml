# Natural gradient by CG as sb3-contrib's TRPO solves for it: (G + 0.1 I) p = grad U, at most 15
# products, stopping at |r|^2 < 1e-10 (docs/trpo-parity.md).
defaults:
  - natural_cg
  - _self_
cg_iterations: 15
cg_damping: 0.1
