# Pre-registration (issue 37, items 4 and 6): approximate Newton against the RL zoo's tuned TRPO
# and PPO on MuJoCo at 1,000,000 steps, and pgn's natural gradient against the same TRPO.
# Committed before any of its runs. The runs are made by the commit that last changed this
# file before them, from a git worktree at that commit with a virtual environment of its own
# (docs/claims.md, "Frozen code"); every record names its commit, and a record of another
# commit or with uncommitted changes is not this plan's.
#
# What was seen before this file, all exploratory and on other seeds (100-102, 0-2): 100,000-
# step runs on Hopper-v5, Walker2d-v5 and HalfCheetah-v5 of pgn's directions on TRPO-like
# settings and of TRPO at its defaults (docs/trpo-parity.md); nothing at 1,000,000 steps on
# this code, and nothing of the zoo presets' runs.
#
# Blocks, run one after the other, each resumable (a finished run is never run again; a killed
# pgn run resumes from its checkpoint bit for bit, a killed peer from its last save):
#
#   python -m pgn.experiments.compare --envs ENV --seeds N --first-seed 300 --budget 1000000
#     --methods "TRPO (zoo)" "PPO (zoo)" "natural, zoo TRPO preset"
#               "approximate_newton, zoo TRPO preset"
#     --reference "approximate_newton, zoo TRPO preset" --out runs/mujoco-1m --jobs 2
#
# with ENV, N = Hopper-v5, 10; Walker2d-v5, 10; HalfCheetah-v5, 5. Each block's records (one row
# a run, with its commit) are committed to docs/results/data/mujoco_1m.jsonl as it finishes,
# with its measured wall time.
environments:
  Hopper-v5: [300, 301, 302, 303, 304, 305, 306, 307, 308, 309]
  Walker2d-v5: [300, 301, 302, 303, 304, 305, 306, 307, 308, 309]
  HalfCheetah-v5: [300, 301, 302, 303, 304]
budget: 1000000  # environment steps a run
episodes: 32  # final return: mean undiscounted return of 32 fresh episodes of the stochastic
  # policy (its observations through the run's frozen normalisation), their resets shared by
  # every method (pgn.experiments.compare.run_one); the zoo's own benchmark is deterministic
methods:
  trpo: TRPO (zoo)  # sb3-contrib TRPO, conf/zoo/trpo.yml's entry, VecNormalize as the zoo
  ppo: PPO (zoo)  # Stable-Baselines3 PPO, conf/zoo/ppo.yml's entry, as the zoo runs it
  natural: natural, zoo TRPO preset  # pgn natural gradient, the TRPO entry's settings
  approximate_newton: approximate_newton, zoo TRPO preset  # pgn approximate Newton (Gauss-
    # Newton part of H2 weighted by Q-hat shifted to >= 0 and scaled to its mean), same settings
alpha: 0.05
primary:
  parity: >-
    On each environment, pgn's natural gradient against TRPO (zoo): the paired differences
    d_s = R_natural,s - R_trpo,s over the environment's seeds, and two one-sided paired t tests
    (TOST) against the margin m = 0.10 x the mean of R_trpo over the same seeds. "Equivalent"
    if the 90% t interval of the mean of d lies inside (-m, +m); "not equivalent" if it lies
    wholly outside; "inconclusive" otherwise. The target "natural gradient is TRPO" is met if
    all three environments are "equivalent" (an intersection-union test: no correction).
  approximate_newton: >-
    On each environment, approximate Newton against TRPO (zoo): d_s = R_an,s - R_trpo,s, the
    mean with its two-sided 95% paired t interval. The target is met on an environment if the
    interval's lower end is above -0.05 x the mean of R_trpo there, and overall if it is met on
    all three and the IQM of approximate Newton's normalised scores over all its runs is at
    least TRPO's; a score is normalised by the mean of R_trpo on its environment (TRPO's mean
    is 1 by construction), the IQM the interquartile mean over the 25 runs of each method, with
    rliable's stratified-bootstrap 95% interval beside it.
  wall_time: >-
    pgn's wall time per 1,000,000 steps at most TRPO's: on each environment the ratio of the
    median training seconds of approximate Newton's runs to TRPO (zoo)'s, every run on one
    core, two at a time on the same 2-core machine; met if the ratio is at most 1 on each.
bootstrap: {reps: 2000, seed: 0, method: percentile}  # rliable.library.get_interval_estimates,
  # as docs/preregistration/gymnasium.yaml's
power: >-
  Not known beforehand at 1,000,000 steps. On Hopper-v5 earlier paired differences against TRPO
  had an s.d. of 470-680 (docs/results/gymnasium_hopper_trpo.md); at an s.d. of 600 the 95%
  half-width with 10 seeds is about 430, or 12% of a TRPO mean of 3,500, so the -5% target
  needs approximate Newton to be ahead of TRPO by some 7% to be met, and the parity TOST within
  10% needs a mean difference near 0. With 5 seeds on HalfCheetah-v5 the intervals are wider
  again. Either target may be "not met" for want of seeds, and the report says so.
secondary:
  - every method's final return, its mean with the seeds' standard error, and the published
    scores beside them with their protocols (docs/results/data/published_mujoco.yaml)
  - rliable's IQM, probability of improvement and performance profiles over the three
    environments, normalised as above; approximate Newton against PPO (zoo) and natural gradient
  - the learning curves with their bands, and the late training returns (still learning at
    1,000,000 steps?)
  - training seconds per 100,000 steps of every method
