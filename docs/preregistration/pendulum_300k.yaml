# Pre-registration of a follow-up to make compare (issue 23): Pendulum-v1 at 300,000 steps on
# fresh seeds. Committed before any of its runs. Why: at 100,000 steps (docs/results/gymnasium.md)
# every trust-region method was still rising on Pendulum-v1 and the final returns spread widely
# (TRPO -934.7 .. -169.3), so the paired differences approximate Newton - TRPO had a standard
# deviation of about 344: with 10 seeds the 95% t interval's half-width is then about 246, and the
# target (lower end above -150) asks for a mean difference above about +96, which a method as
# good as TRPO misses most of the time. Three times the budget lets the methods approach their
# plateau, where the spread should shrink; this tests the same target there. Seeds 10-19 were
# never run by any pgn comparison. pgn's configuration is env=gymnasium's default, unchanged
# (max_kl 0.03, chosen on seeds 1000-1001).
#   python -m pgn.experiments.compare --envs Pendulum-v1 --seeds 10 --first-seed 10
#     --budget 300000 --methods "approximate_newton, actor-critic, Gauss-Newton"
#     "natural, actor-critic" TRPO --out runs/compare-pendulum-300k --name gymnasium_pendulum_300k
#     --publish docs/results --plan docs/preregistration/pendulum_300k.yaml
environments: [Pendulum-v1]
seeds: [10, 11, 12, 13, 14, 15, 16, 17, 18, 19]  # seeds.master of pgn; seed= of TRPO
budget: 300000  # environment steps a run
episodes: 32  # final return: mean undiscounted return of 32 fresh episodes of the stochastic
  # policy, their resets shared by every method (pgn.experiments.compare.episode_returns)
reference: approximate_newton, actor-critic, Gauss-Newton  # env=gymnasium's default
natural: natural, actor-critic
peer: TRPO
methods:
  - approximate_newton, actor-critic, Gauss-Newton
  - natural, actor-critic
  - TRPO
alpha: 0.05
primary:
  targets: >-
    The 95% t interval of the mean paired difference reference - TRPO over the 10 seeds has its
    lower end above targets[Pendulum-v1] = -150: met, or missed by (target - lower end).
  natural: >-
    The reference against natural gradient on the same estimator: two-sided sign test on the 10
    paired differences, Holm across the two pairs (natural gradient, TRPO), the verdict rule of
    pgn.experiments.paired. With 10 seeds and Holm over 2, 9 of 10 can reach a verdict.
  wall_time: >-
    The reference's mean training seconds per 100,000 steps against TRPO's, in this invocation
    (one run at a time on one core while another job holds the other): a measurement, not a test.
targets: {Pendulum-v1: -150}
normalisation:
  Pendulum-v1: [-1207.2, -150]  # as in gymnasium.yaml
bootstrap: {reps: 2000, seed: 0, method: percentile}
secondary:
  - rliable's aggregates and P(reference > natural) on one environment (reported, not tested)
  - the late training returns (is anyone still learning at 300,000 steps?)
