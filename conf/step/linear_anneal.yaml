name: linear_anneal
alpha: 1.0
