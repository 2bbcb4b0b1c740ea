master: 0
n_experiments: 8
repetition: 0
tuning: 0
