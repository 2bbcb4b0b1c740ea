name: newton
floor: 1.0e-8
