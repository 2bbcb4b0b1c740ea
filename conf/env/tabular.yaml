# A random sparse tabular MDP with a Gibbs policy (pgn.envs.tabular.random_mdp).
name: tabular
n_states: 12
n_actions: 4
n_features: 6
gamma: 0.9
branching: 3
reward_density: 0.25
estimator: exact
horizon: 60
n_trajectories: 100
evaluation_trajectories: 200
init_scale: 0.5
