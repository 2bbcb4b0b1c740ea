name: natural_cg
floor: 1.0e-8
cg_tolerance: 1.0e-10
cg_iterations: 0  # 0: at most d curvature products
cg_damping: 0.0  # CG on A + lambda I, lambda = cg_damping x A's curvature along grad U
