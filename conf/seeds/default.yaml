master: 0
n_experiments: 8
repetition: 0
lanes: 1
tuning: 0
