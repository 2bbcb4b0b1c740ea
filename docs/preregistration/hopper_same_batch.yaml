# Pre-registration (issue 23, "why approximate Newton trails natural gradient on Hopper"):
# approximate Newton and natural gradient compared on the same batches along the Hopper block's
# own paths. Committed before any of its replays.
#
# What was seen before this file: the Hopper block's results (docs/results/gymnasium-1000k.md:
# approximate Newton - natural gradient -431.3 [-1040.8, +178.2] on final return, 1-4 by seed,
# inconclusive) and, from those runs' histories, each run's own mean exact surrogate gain per
# step (approximate Newton's paths 0.0293-0.0305 over their first 245 iterations, natural
# gradient's 0.0295-0.0322). No run has computed both directions on one batch.
#
# Design: each of the block's 10 pgn runs (approximate Newton, Gauss-Newton part, and natural
# gradient; seeds 0-4; runs/compare-full/Hopper-v5 of that block) is replayed from its own
# config.yaml with the other direction as a shadow (pgn.trainer.shadow): at every iteration both
# directions are computed from the one estimate and sized by the one trust region (max_kl 0.03
# of the mean per-state KL, TRPO's backtracking), the run taking its own step as before. A
# replay must walk its original's path bit for bit (every iteration's parameters equal to its
# history's); if one does not, the study is void and says so.
#
#   python -m pgn.experiments.same_batch --runs runs/compare-full/Hopper-v5 --seeds 0 1 2 3 4
#     --out runs/same_batch --publish docs/results
#     --plan docs/preregistration/hopper_same_batch.yaml
environment: Hopper-v5
seeds: [0, 1, 2, 3, 4]
paths: ["approximate_newton, actor-critic, Gauss-Newton", "natural, actor-critic"]
alpha: 0.05
statistic: >-
  For a replayed run r, over all its iterations k: R_r = sum_k g_AN(k) / sum_k g_nat(k), where
  g(k) is the exact surrogate gain L(w') - L(w) on iteration k's batch of that direction's
  trust-region step (0 where the step is 0: no improvement found). R_r < 1: on the same batches,
  approximate Newton's steps buy less of the surrogate that the trust region maximises.
primary: >-
  One-sample t test of log R_r = 0 over the 10 replays (5 on approximate Newton's paths, 5 on
  natural gradient's), two-sided, alpha 0.05, a family of one. "Approximate Newton buys less
  per step" if p < 0.05 and the mean log R is negative, "more" if p < 0.05 and positive,
  "inconclusive" otherwise; the 95% t interval of the mean log R is reported with exp() of its
  ends (the geometric-mean ratio).
prediction: >-
  R < 1. To first order in the step, the trust region's gain of a direction q is
  sqrt(2 max_kl) grad U . q / sqrt(q.Kq), largest for q = K^-1 grad U (natural gradient, whose
  Fisher is K under state_weighting=uniform): approximate Newton can only match it through the
  surrogate's higher-order terms or the backtracking.
secondary:
  - the same ratio of first-order gains, sum beta grad U . q (descriptive)
  - the mean over iterations of the K-metric cosine between the two directions (descriptive)
  - the share of iterations in which approximate Newton's exact gain is the larger (descriptive)
  - R_r by path kind and along the run (10 bins of iterations), a figure (descriptive)
not_measured: >-
  Whether a larger surrogate gain on the batch is a larger gain in return: the surrogate is
  measured on the samples the step was computed from; nothing here measures the steps on fresh
  episodes.
