# Tetris 10 x 20 with a Gibbs policy over Bertsekas-Tsitsiklis afterstate features.
name: tetris
width: 10
height: 20
features: bertsekas
direction_games: 1000
evaluation_games: 1000
final_games: 1000
initial: []
max_placements: 0
threads: 1
