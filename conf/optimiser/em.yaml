name: em
floor: 1.0e-8
