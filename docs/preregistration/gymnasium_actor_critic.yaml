# Pre-registration of the Gymnasium direction test (issue 23, item 7: "approximate Newton against
# natural gradient on the same estimator"). Committed before any of its runs; run by
#   python -m pgn.experiments.compare --envs Acrobot-v1 Pendulum-v1 --seeds 10 --budget 100000 \
#       --methods "approximate_newton, actor-critic" "natural, actor-critic" \
#       --reference "approximate_newton, actor-critic" --jobs 2 --out runs/compare-actor-critic
# Anything its report shows beyond `primary` is secondary (exploratory).
claim: >-
  With one estimate feeding both (env=gymnasium's actor-critic estimator: GAE(0.95), a critic,
  states weighted uniformly, H2 weighted by Q-hat shifted to >= 0) and TRPO's trust-region step
  (max_kl 0.01 of the mean per-state KL) for both, approximate Newton's direction ((-H2) p =
  grad U by 10 CG products, damping 0.1) reaches a higher final return than natural gradient's
  (G p = grad U, the same solver).
protocol: conf/env/gymnasium.yaml at this commit, unchanged; optimiser=approximate_newton_network
  against optimiser=natural_network
environments: [Acrobot-v1, Pendulum-v1]  # CartPole-v1 left out: both reached 500 on the two
  # exploratory seeds (0, 1) at 100k steps, so it cannot separate them
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]  # seeds.master; none run on these environments before
budget: 100000  # environment steps (samples_budget; a run ends at the first iteration past it)
primary:
  statistic: >-
    d_s = R_AN,s - R_natural,s, R the mean undiscounted return of 32 fresh episodes of the final
    stochastic policy, their resets shared by both methods (pgn.experiments.compare)
  test: sign test, two-sided, on the 10 paired seeds of each environment
  family: the two environments, Holm (pgn.experiments.paired.family)
  alpha: 0.05
  rule: >-
    pgn.experiments.paired's verdict on the Holm-adjusted sign test: supported if p < alpha
    and approximate Newton wins more pairs; not supported if p < alpha the other way;
    otherwise inconclusive. An overall verdict: supported only if no environment is not
    supported and at least one is supported.
  n: 10 seeds per environment (the smallest two-sided sign-test p is 0.002)
departures: >-
  max_kl = 0.01 is TRPO's default, not re-chosen on held-out seeds (issue 23 asks for that);
  TRPO and PPO are not part of this test.
secondary:
  - median difference with its order-statistic 95% interval, mean with its t interval, Wilcoxon
  - return against steps
