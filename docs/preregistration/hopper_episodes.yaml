# Pre-registration (issue 23): do episodes carried across batches help approximate Newton on
# Hopper-v5? Committed before any of its runs.
#
# Why: with env.episodes=restart (env=gymnasium's default) every batch resets its 4
# sub-environments and takes 512 steps in each, so pgn never trains on an episode's steps past
# its 512th, while Hopper-v5's episodes run to 1,000. Exploratory, read before this file: whole
# episodes inside a batch (2 x 1,024 steps) gave +929 and -180 on seeds 0 and 1
# (docs/results/gymnasium_hopper_batches.md). env.episodes=continue (pgn.estimators.
# episode_stream) keeps 4 x 512 and lets episodes go on across batches, as SB3's rollouts do;
# only that key differs between the two methods below.
#
#   python -m pgn.experiments.compare --envs Hopper-v5 --seeds 6 --first-seed 20
#     --budget 1000000 --methods "approximate_newton, actor-critic, Gauss-Newton, episodes continue"
#     "approximate_newton, actor-critic, Gauss-Newton"
#     --reference "approximate_newton, actor-critic, Gauss-Newton, episodes continue"
#     --out runs/compare-hopper-episodes --name gymnasium_hopper_episodes --publish docs/results
#     --title "Hopper-v5: episodes carried across batches against restarted"
environment: Hopper-v5
seeds: [20, 21, 22, 23, 24, 25]  # seeds.master; never run on Hopper by any pgn comparison
budget: 1000000  # environment steps a run
episodes: 32  # final return: mean undiscounted return of 32 fresh episodes of the stochastic
  # policy, their resets shared by both methods (pgn.experiments.compare.episode_returns)
reference: approximate_newton, actor-critic, Gauss-Newton, episodes continue
other: approximate_newton, actor-critic, Gauss-Newton  # env=gymnasium's default (restart)
alpha: 0.05
primary: >-
  The paired t test, two-sided, on the 6 differences of final return (reference - other), at
  alpha 0.05, a family of one: "continue helps" if the 95% t interval lies above 0, "continue
  hurts" if below, "inconclusive" otherwise. Why t and not the project's sign test: with 6 seeds
  the sign test rejects only at 6-0; the sign test is reported beside it as a robustness check.
decision: >-
  If and only if the primary verdict is "continue helps", env=gymnasium's default becomes
  env.episodes=continue (and make compare's report must then be run again); otherwise restart
  stays the default and continue an option.
power: >-
  The two exploratory differences (+929, -180) have an s.d. of about 780; at that spread the
  95% half-width with 6 seeds is about 820, so only a mean gain of that order can be detected.
  An inconclusive verdict is then no evidence that continue does not help.
secondary:
  - the sign test and Wilcoxon on the same differences (compare's report)
  - the late training returns (is either still learning at 1,000,000 steps?)
  - training seconds per 100,000 steps of each (the simulators' state saved every iteration)
