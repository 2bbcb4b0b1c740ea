# Pre-registration of the Tetris confirmation (issue 24, item 3). Committed before any of its runs;
# pgn.experiments.tetris_confirm runs exactly this and reads its test from here. Anything the report
# shows beyond `primary` is labelled secondary (exploratory).
claim: >-
  Approximate Newton (full H2) reaches a higher score than natural gradient on Tetris, the one
  verdict of the exploratory tetris_claim (24 repetitions on seeds.master 0) that came out
  supported (ratio 1.19 [1.05, 1.35] at iteration 30, Holm p 0.033).
protocol: experiment=tetris_claim  # conf/experiment/tetris_claim.yaml, unchanged
optimisers: [natural, approximate_newton]
master: 2  # fresh seeds: tetris_claim used 0, its tolerance variant 1
repetitions: 23
primary:
  reference: approximate_newton
  other: natural
  mark: 30  # iteration whose policy is scored (the run's 1,000 fresh final games)
  statistic: >-
    paired t test, two-sided, on d_r = log(1 + L_AN,r) - log(1 + L_natural,r) over repetitions r,
    L the mean lines per game at the mark
  alpha: 0.05
  family: this test alone (no other test shares its alpha)
  rule: >-
    supported if p < alpha and mean d > 0; not supported if p < alpha and mean d < 0; otherwise
    inconclusive. No verdict until all repetitions have finished.
power: >-
  sd of d = 0.313 (the larger of the exploratory pooled 0.307 and its replication half's 0.313),
  raised to its one-sided 80% upper confidence bound on 23 degrees of freedom, 0.362; smallest
  effect of interest a 25% higher 1 + L (delta = log 1.25); alpha 0.05 two-sided; power 0.8 ->
  23 repetitions (pgn.paired.sample_size, the noncentral t).
secondary:
  - the same pair at iteration 12
  - the sign test of the primary pair (wins-losses)
