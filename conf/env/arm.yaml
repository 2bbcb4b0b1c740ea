# The feedback-linearised N-link arm with exact Gaussian inference (supplement 6.7).
name: arm
links: 3
dt: 0.1
horizon: 100
initial_variance: 0.05
transition_variance: 0.05
reward_variance: 0.1
