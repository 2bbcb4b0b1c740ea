# Common random numbers: every candidate on the unit direction, scored with one seed.
name: step_set
candidates: [0.1, 0.5, 1.0, 2.0, 4.0]
