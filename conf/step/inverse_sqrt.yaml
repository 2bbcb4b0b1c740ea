name: inverse_sqrt
alpha: 1.0
