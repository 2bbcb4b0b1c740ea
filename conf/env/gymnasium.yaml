# @package _global_
# env=gymnasium: any Gymnasium environment with a network policy, in the configuration measured
# to compete with TRPO (issue 23; docs/own-problem.md): the actor-critic estimator on batches of
# steps (pgn/estimators/step_batches.py: GAE, a critic, states weighted uniformly, H2 weighted by
# Q-hat shifted to >= 0), approximate Newton by CG, and TRPO's trust-region step. Every choice is
# a key: env.rollout=episodes gives the paper's episodic estimator, optimiser= and step= others.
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
