# @package _global_
# env=gymnasium: any Gymnasium environment with a network policy, on sb3-contrib TRPO's own
# settings where pgn has them (docs/trpo-parity.md, docs/own-problem.md): the actor-critic
# estimator on batches of steps (pgn/estimators/step_batches.py: GAE, a critic, states weighted
# uniformly, episodes that go on across batches, observations normalised as VecNormalize does,
# H2 weighted by Q-hat shifted to >= 0 and scaled to its mean), approximate Newton by CG, and
# TRPO's trust-region step. Every choice is a key: env.rollout=episodes gives the paper's
# episodic estimator, optimiser= and step= others.
defaults:
  - /schema/env@env: gymnasium
  - override /optimiser: approximate_newton_network
  - override /step: gymnasium_trust_region
  - _self_
env:
  rollout: steps
  num_envs: 4
  n_steps: 512
  critic: mlp
policy:
  init: orthogonal  # SB3's MlpPolicy's (ortho_init)
