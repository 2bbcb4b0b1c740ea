name: fixed
alpha: 1.0
