# Pre-registration (issue 23, item 6): make compare SCALE=full's Hopper-v5 block, seeds 0-4 at
# 1,000,000 steps, the five methods of make compare. Committed before any of its runs.
#
# What was seen before this file: seed 0 of this very block, once, exploratory
# (docs/results/gymnasium_hopper_seed0.md: approximate Newton 1,597, TRPO 2,628, natural
# gradient 1,191); approximate Newton against TRPO on seeds 20-25 (docs/results/
# gymnasium_hopper_trpo.md: -464.5 [-962.6, +33.7]). Seed 0 is therefore not fresh; seeds 1-4
# are. The block is run on its own (the 100,000-step block of SCALE=full is docs/results/
# gymnasium.md's, already run), into the directory make compare SCALE=full uses, so that a later
# `make compare SCALE=full` reuses these runs:
#
#   python -m pgn.experiments.compare --envs Hopper-v5 --seeds 5 --budget 1000000
#     --out runs/compare-full --name gymnasium-1000k --publish docs/results
#     --title "Hopper-v5 at 1,000,000 steps: make compare SCALE=full's second block"
#
# (the primary methods first, --methods "approximate_newton, actor-critic, Gauss-Newton"
# "natural, actor-critic" TRPO, then the same command with make compare's five; a row already
# written is never run again, so the order changes no number.)
environment: Hopper-v5
seeds: [0, 1, 2, 3, 4]  # seeds.master of pgn; seed= of TRPO and PPO
budget: 1000000  # environment steps a run
episodes: 32  # final return: mean undiscounted return of 32 fresh episodes of the stochastic
  # policy, their resets shared by every method (pgn.experiments.compare.episode_returns)
reference: approximate_newton, actor-critic, Gauss-Newton  # env=gymnasium's default
pairs: [TRPO, "natural, actor-critic"]  # the reference against each: the family of the primary
methods:
  - approximate_newton, actor-critic, Gauss-Newton
  - natural, actor-critic
  - steepest, actor-critic
  - TRPO
  - PPO
alpha: 0.05
primary: >-
  For each of the two pairs, the paired t test, two-sided, on the 5 differences of final return
  d_s = R_reference,s - R_other,s, with Holm's correction over the family of two: "the
  reference returns more" if the Holm-adjusted p is below 0.05 and the mean is positive, "the
  reference returns less" if below 0.05 and negative, "inconclusive" otherwise. The unadjusted
  95% t interval is reported beside it. Why t and not the project's sign test: with 5 seeds the
  sign test cannot reject at all (5-0 gives a two-sided p of 0.0625).
power: >-
  On seeds 20-25 the differences approximate Newton - TRPO had an s.d. of about 470; at that
  spread the 95% half-width with 5 seeds is about 590, so only a gap of that size can reach a
  verdict. An inconclusive verdict is then no evidence that the methods are equal.
secondary:
  - >-
    approximate Newton - TRPO pooled over the 11 seeds 0-4 and 20-25 (the latter from
    docs/results/data/gymnasium_hopper_trpo.jsonl, same code and command but the seeds), paired
    t two-sided; not confirmatory, since 6 of its 11 differences were seen before this file
  - the sign test, Wilcoxon and the median difference on the 5 seeds (compare's report)
  - every method against the reference (steepest ascent, PPO), compare's report
  - the late training returns (is any method still learning at 1,000,000 steps?)
  - training seconds per 100,000 steps of each method, two runs at a time on 2 cores
