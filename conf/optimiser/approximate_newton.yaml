name: approximate_newton
floor: 1.0e-8
