name: natural_cg
floor: 1.0e-8
cg_tolerance: 1.0e-10
cg_iterations: 0  # 0: at most d curvature products
