# The 2-D nonlinear system with the perturbation policy, forward sampling (supplement 6.8).
name: nonlinear
horizon: 80
n_trajectories: 50
evaluation_trajectories: 200
final_trajectories: 2000
sigma_eps: 2.0
noise: 0.02
start_noise: 0.001
radius: 0.1
w_low: [0.0, -8.0]
w_high: [60.0, 0.0]
