# Pre-registration of the claims report at make reproduce's small scale (issue 24, items 1-4).
# Committed before the runs it governs: `make reproduce` (SCALE=small) on seeds.master 3, which no
# run of these experiments has used (every earlier make reproduce ran on master 0, whose results
# were seen and shaped this file: they are exploratory). pgn.experiments.claims reads the families,
# pairs, statistics and rules from here; a row of the report that this file does not list is
# labelled secondary. The Tetris claim has its own pre-registration (tetris_confirmation.yaml).
scale: small
master: 3  # seeds.master of every sweep of make reproduce (pgn.experiments.sweeps.SCALES)
alpha: 0.05
rule: >-
  Per family: each pair (A, B) gets a two-sided sign test on its untied paired outcomes, Holm-
  adjusted across the family's pairs (pgn.experiments.paired.family). Supported if the Holm p <
  alpha and A wins more pairs than it loses; not supported if the Holm p < alpha and A loses more;
  not testable at this n if the smallest p the sign test can reach with the pair's u untied
  outcomes, 2 * 0.5^u, exceeds alpha (u <= 5); inconclusive otherwise. Exact checks (theorems and
  identities, computed) are counted apart from these verdicts, and findings get no verdict.
# A is expected to win; the journal's Gauss-Newton question is (gauss_newton, approximate_newton).
pairs: &pairs
  - [approximate_newton, steepest]
  - [approximate_newton, natural]
  - [approximate_newton, em]
  - [diagonal_newton, steepest]
  - [gauss_newton, approximate_newton]
families:
  tabular_exact:
    sweep: tabular  # tabular_compare, 12 states, exact statistics, step=tabular_search (EM fixed)
    estimator: exact
    measure: log_ratio  # the machine-readable form of `statistic` (pgn.experiments.claim_rows)
    tie: 1.0e-9
    n: 8
    pairs: *pairs
    statistic: log(U_A / U_B) of the final exact U; |d| <= 1e-9 is a tie (rounding at one optimum)
  tabular_forward:
    sweep: tabular  # the same instances, sampled statistics (env.estimator=forward)
    estimator: forward
    measure: log_ratio
    tie: 1.0e-9
    n: 8
    pairs: *pairs
    statistic: log(U_A / U_B) of the final exact U; |d| <= 1e-9 is a tie
  tetris:
    sweep: tetris  # tetris_small, 12 iterations
    measure: log_ratio
    tie: 0.0
    n: 3  # not testable at this n (smallest sign-test p 0.25), stated before the runs
    pairs:
      - [approximate_newton, steepest]
      - [approximate_newton, natural]
      - [diagonal_newton, steepest]
      - [gauss_newton, approximate_newton]
    statistic: log(L_A / L_B) of the final Gibbs lines per game on fresh games; equal is a tie
  arm_fixed: &arm
    sweep: arm  # arm_small, the 8 evaluated instances, each optimiser at its tuned line search
    noise: fixed
    measure: time_to_target
    tie: 0.0
    n: 8
    pairs:
      - [approximate_newton, steepest]
      - [approximate_newton, natural]
      - [approximate_newton, em]
      - [diagonal_newton, steepest]
      - [gauss_newton, approximate_newton]
      - [approximate_newton, newton]
    statistic: >-
      time to target, censored: iterations to 99% of the instance's best U (the best any optimiser
      reached on it), a run that never reaches it censored at its last iteration. A pair's outcome:
      A wins if A reached it and B did not, or both did and A took fewer iterations; a tie if
      neither did or both took the same number; else B wins. The sign test tests the paired win
      probability wins / (wins + losses) against 1/2.
    secondary: >-
      per method the share reaching the target with its Clopper-Pearson 95% interval and the
      Kaplan-Meier median iterations with its 95% interval (Brookmeyer-Crowley, log-log Greenwood);
      the exact McNemar test on the pairs where exactly one reached it; the win probability's
      Clopper-Pearson interval; the geometric-mean ratio of iterations on the pairs where both
      reached it (t interval on the log ratio); the same times in seconds (each lane's share of a
      batch on a shared machine: reported beside, never tested)
  arm_learned:
    <<: *arm
    noise: learned
  arm_two_phase:
    <<: *arm
    noise: two_phase
  nonlinear:
    sweep: nonlinear  # nonlinear_small, rows 0-49; scales tuned on rows 50-59 (grids grown past
    # an edge their best lies on, pgn.experiments.sweeps.extended)
    measure: difference
    tie: 0.0
    n: 50
    pairs: *pairs
    statistic: U_A - U_B of the final U on 2,000 fresh trajectories; equal is a tie
natural_step:
  claim: >-
    alpha = 1 is approximate Newton's natural step where log pi is quadratic in w (the EM
    equivalence): on the 3-link arm with sigma fixed, the step p_AN = (-H2)^-1 grad U (on the
    gains) increases U, and the line-optimal alpha* = argmax_alpha U(w + alpha p_AN) lies near 1.
  instances: 20  # arm_small's problem (H = 30), problem and gains seeded 9000 + i, 9100 + i, 9200 + i
  search: alpha in [0, 8] (bounded scalar search); an alpha* within 1e-3 of 8 is censored at 8
  search_high: 8  # the machine-readable forms of `search` and `rule`
  accept: [0.5, 2]
  statistic: >-
    (a) the number of instances with U(w + p_AN) > U(w); (b) the median of alpha* with its
    order-statistic 95% interval (pgn.experiments.paired.median_interval)
  rule: >-
    supported if (a) holds on all instances and (b)'s interval lies inside [0.5, 2] (alpha* within
    a factor 2 of 1: an imprecise interval cannot support the claim); not supported if (a) fails
    on an instance or (b)'s interval lies outside [0.5, 2] entirely; inconclusive otherwise.
  finding: >-
    the Gibbs measurement (tabular MDPs with an interior maximiser, not log-quadratic) is reported
    as a finding beside it, with no verdict.
