# Any registered Gymnasium environment on gymnasium.vector (issue 10): env.id=Acrobot-v1 ...
# The policy is policy=mlp (conf/policy/); the optimisers are steepest, natural_cg and
# approximate_newton_cg (Hessian-free), the steps schedules or step sets (a sampled objective).
name: gymnasium
id: CartPole-v1
num_envs: 16
vectorization: sync
max_steps: 500
gamma: 0.99
baseline: none
reward_offset: 0.0
evaluation_episodes: 16
final_episodes: 64
