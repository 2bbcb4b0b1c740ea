# rl-baselines3-zoo's tuned TRPO hyperparameters (pgn.experiments.zoo): each entry as the zoo
# resolves it (its anchors merged, its !!float tags as numbers), under the id it is used for.
# `entry` is the zoo's own key: the zoo tunes MuJoCo on v4, and its v4 entry stands for v5 here.
source:
  repository: DLR-RM/rl-baselines3-zoo
  file: hyperparams/trpo.yml
  commit: 22e3ff2450fd92033f7f032915e1f64894a09584
  blob: 0a3c7b0a8998460340837bfc487f73cbb43fc70e  # the file's git blob (tests/data/zoo/trpo.yml is it)
  version: 2.9.0a2  # rl_zoo3/version.txt at that commit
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
Walker2d-v5:
  entry: Walker2d-v4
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
HalfCheetah-v5:
  entry: HalfCheetah-v4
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
  target_kl: 0.04
Pendulum-v1:
  entry: Pendulum-v1
  n_envs: 2
  n_timesteps: 100000
  policy: MlpPolicy
  n_steps: 1024
  gamma: 0.9
  n_critic_updates: 15
  use_sde: true
  sde_sample_freq: 4
