# Common random numbers: every candidate on the unit direction, scored with one seed.
name: step_set
candidates: [0.1, 0.5, 1.0, 2.0, 4.0]
# > 0: the smallest candidate scoring within `tolerance` standard errors of the best (z = 1: the
# one-standard-error rule; a longer step must beat the noise of the evaluation games)
tolerance: 0.0
