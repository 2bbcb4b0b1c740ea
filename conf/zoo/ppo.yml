# rl-baselines3-zoo's tuned PPO hyperparameters (pgn.experiments.zoo), each entry as the zoo
# resolves it, under the id it is used for; `entry` is the zoo's own key (v4 for MuJoCo's v5).
source:
  repository: DLR-RM/rl-baselines3-zoo
  file: hyperparams/ppo.yml
  commit: 22e3ff2450fd92033f7f032915e1f64894a09584
  blob: 1f2f25dbba6a813ebc3987877ba1844495089eb4  # the file's git blob (tests/data/zoo/ppo.yml is it)
  version: 2.9.0a2  # rl_zoo3/version.txt at that commit
Hopper-v5:
  entry: Hopper-v4
  normalize: true
  n_envs: 1
  policy: MlpPolicy
  n_timesteps: 1000000
  batch_size: 32
  n_steps: 512
  gamma: 0.999
  learning_rate: 9.80828e-05
  ent_coef: 0.00229519
  clip_range: 0.2
  n_epochs: 5
  gae_lambda: 0.99
  max_grad_norm: 0.7
  vf_coef: 0.835671
  policy_kwargs: "dict( log_std_init=-2, ortho_init=False, activation_fn=nn.ReLU, net_arch=dict(pi=[256, 256], vf=[256, 256]) )"
Walker2d-v5:
  entry: Walker2d-v4
  normalize: true
  n_envs: 1
  policy: MlpPolicy
  n_timesteps: 1000000
  batch_size: 32
  n_steps: 512
  gamma: 0.99
  learning_rate: 5.05041e-05
  ent_coef: 0.000585045
  clip_range: 0.1
  n_epochs: 20
  gae_lambda: 0.95
  max_grad_norm: 1
  vf_coef: 0.871923
HalfCheetah-v5:
  entry: HalfCheetah-v4
  normalize: true
  n_envs: 1
  policy: MlpPolicy
  n_timesteps: 1000000
  batch_size: 64
  n_steps: 512
  gamma: 0.98
  learning_rate: 2.0633e-05
  ent_coef: 0.000401762
  clip_range: 0.1
  n_epochs: 20
  gae_lambda: 0.92
  max_grad_norm: 0.8
  vf_coef: 0.58096
  policy_kwargs: "dict( log_std_init=-2, ortho_init=False, activation_fn=nn.ReLU, net_arch=dict(pi=[256, 256], vf=[256, 256]) )"
Pendulum-v1:
  entry: Pendulum-v1
  n_envs: 4
  n_timesteps: 100000
  policy: MlpPolicy
  n_steps: 1024
  gae_lambda: 0.95
  gamma: 0.9
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: 0.001
  clip_range: 0.2
  use_sde: true
  sde_sample_freq: 4
