name: steepest
floor: 1.0e-8
