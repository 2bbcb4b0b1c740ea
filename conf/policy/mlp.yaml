# env=gymnasium's policy: a multilayer perceptron through pgn.TorchPolicy (categorical head for
# Discrete actions, diagonal Gaussian for Box actions). hidden: [] is a linear policy.
name: mlp
hidden: [64, 64]
activation: tanh
log_std: state_independent
