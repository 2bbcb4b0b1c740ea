# The feedback-linearised N-link arm with exact Gaussian inference (supplement 6.7).
name: arm
links: 3
dt: 0.1
horizon: 100
initial_variance: 0.05
transition_variance: 0.05
reward_variance: 0.1
# sigma, the policy's noise: learned with the rest | fixed at its initial value | two_phase (fixed
# for iterations 1 .. noise_release - 1, learned from noise_release on)
noise: learned
noise_release: 150
