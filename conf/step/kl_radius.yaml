# alpha = sqrt(2 max_kl / p^T G p): every step moves the policy by about max_kl of mean KL
# divergence (TRPO's step without its backtracking; pgn/steps/kl_radius.py). Needs the Fisher.
name: kl_radius
max_kl: 0.01
