# Crowd simulation runs (workflow step 6): layouts x worker counts x seeds.
layouts: all            # "all" (every layout of data/layouts) or a list of ids
worker_counts: [50, 100]
seeds: [0, 1, 2]        # each seed has its role in `split` (train 0, val 1, test 2)
duration_s: 1800
trajectories: first     # record trajectories for: none | first (run of each layout) | all
backend: loky           # joblib backend: loky (local processes) | ray (the cluster extra)
n_jobs: 2
dt: 0.2
neighbor_dist: 3.0
max_neighbors: 8
time_horizon: 2.0
time_horizon_obst: 1.0
render_seconds: 120     # length of the GIF of the first run
