# Approximate Newton (pgn.sb3.ApproximateNewton) in the RL zoo's format: the zoo's tuned TRPO
# entry of each environment (conf/zoo/trpo.yml, its source recorded there) plus the curvature's
# keys. `python -m pgn.sb3.train --algo an --env Hopper-v5 --hyperparams conf/zoo/an.yml`.
Hopper-v5:
  entry: Hopper-v4
  normalize: true
  n_envs: 2
  n_timesteps: 1000000
  policy: MlpPolicy
  batch_size: 128
  n_steps: 1024
  gamma: 0.99
  gae_lambda: 0.95
  sub_sampling_factor: 1
  cg_max_steps: 25
  cg_damping: 0.1
  n_critic_updates: 20
  learning_rate: 0.001
  h2_weights: q_shift
  curvature: gauss_newton
