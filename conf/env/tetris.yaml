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
backend: local  # local | ray: each iteration's games in chunks on a Ray cluster (same results)
ray_address: null  # backend ray: the cluster's address (ray start --head); null: a local Ray
ray_cpus: 2  # backend ray with a local Ray: its CPUs
chunk_games: 100  # backend ray: games per Ray task
