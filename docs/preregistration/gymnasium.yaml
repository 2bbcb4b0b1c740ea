# Pre-registration of `make compare` (issue 23, items 4, 6 and 7). Committed before the
# comparison's runs (make compare, seeds 0-9). The max_kl tuning (python -m pgn.experiments.max_kl,
# seeds 1000-1001) had its rule written in pgn/experiments/max_kl.py before its runs began; this
# file was committed while they ran, before any of their results was read. pgn.experiments.aggregate reads `environments`,
# `normalisation`, `targets`, `reference`, `natural`, `peer`, `bootstrap` and `alpha` from here.
# Earlier Gymnasium measurements (docs/results/gymnasium_*.md: Acrobot and Pendulum on seeds
# 0-9 with max_kl 0.01) were seen before this file was written: on those two environments the
# seeds are not fresh, and this test is a replication there. CartPole-v1 had seeds 0 and 1 run
# once in an exploratory harness (both methods reached 500); InvertedPendulum-v5 was never run.
environments: [CartPole-v1, Acrobot-v1, Pendulum-v1, InvertedPendulum-v5]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]  # seeds.master of pgn; seed= of TRPO and PPO
budget: 100000  # environment steps a run
episodes: 32  # final return: mean undiscounted return of 32 fresh episodes of the stochastic
  # policy, their resets shared by every method (pgn.experiments.compare.episode_returns)
reference: approximate_newton, actor-critic, Gauss-Newton  # env=gymnasium's default
natural: natural, actor-critic
peer: TRPO
methods:  # every one on env=gymnasium's one estimator but the two peers, at their defaults
  - approximate_newton, actor-critic, Gauss-Newton
  - natural, actor-critic
  - steepest, actor-critic
  - TRPO
  - PPO
max_kl:
  candidates: [0.003, 0.01, 0.03]
  rule: >-
    pgn.experiments.max_kl: every candidate with each of the three pgn directions on the four
    environments, seeds 1000 and 1001, 50,000 steps; per (environment, direction) the candidates
    ranked by their mean final return; the lowest mean rank over the 12 pairs is chosen, a tie
    going to the one nearest 0.01 in log scale. The chosen value becomes env=gymnasium's
    step.max_kl before the comparison runs.
alpha: 0.05
primary:
  pairs: >-
    Per environment, the reference against each of the other four methods: d_s = R_ref,s -
    R_other,s on the 10 seeds; two-sided sign test, Holm across the four pairs of the
    environment (pgn.experiments.compare.report, holm=methods); pgn.experiments.paired's
    verdict (supported, not supported, inconclusive; "not testable at this n" with 5 or fewer
    untied pairs). With 10 seeds and Holm over 4 pairs, only 10 of 10 (or 9 of 9 with a tie) can
    reach a verdict for the smallest p (4 x 0.00195); 9 of 10 cannot (4 x 0.0215).
  targets: >-
    Per environment, the 95% t interval of the mean paired difference reference - TRPO has its
    lower end above targets[env]: met, or missed by (target - lower end).
  overall_natural: >-
    rliable's probability of improvement P(reference > natural) over the four environments' 10
    runs each, on normalised scores, with its 95% stratified-bootstrap percentile interval
    (bootstrap below): supported if the lower end is above 0.5, not supported if the upper end
    is below 0.5, inconclusive otherwise.
  wall_time: >-
    Per environment, the reference's mean training seconds per 100,000 steps against TRPO's, in
    the same invocation (two runs at a time on 2 cores): met if the ratio is <= 1. A
    measurement, not a test.
targets: {CartPole-v1: -25, Acrobot-v1: -15, Pendulum-v1: -150, InvertedPendulum-v5: -50}
normalisation:
  # score = (R - random) / (best - random). random: the mean return of a uniformly random policy
  # on 100 episodes reset from seed 12345 (pgn.experiments.aggregate.random_score), measured
  # before any run; best: the largest return possible (CartPole 500, InvertedPendulum 1000) or
  # Gymnasium's reward_threshold (Acrobot -100); Pendulum has none, -150 is taken.
  CartPole-v1: [21.7, 500]
  Acrobot-v1: [-499.1, -100]
  Pendulum-v1: [-1207.2, -150]
  InvertedPendulum-v5: [5.0, 1000]
bootstrap: {reps: 2000, seed: 0, method: percentile}  # rliable.library.get_interval_estimates
  # (2,000: rliable's own examples' count; 10,000 took 5 minutes of Mann-Whitney statistics)
secondary:
  - per-method IQM and mean of the normalised scores with 95% stratified-bootstrap intervals
  - probability of improvement of the reference over every other method
  - performance profiles (rliable), return-against-steps curves with bands
  - median differences with their order-statistic intervals, Wilcoxon, paired t
  - step diagnostics (zero steps, backtracks, negative curvature, cosine to the gradient)
