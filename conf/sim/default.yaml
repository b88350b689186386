# Crowd simulation runs (workflow step 6): layouts x worker counts x seeds.
layouts: all            # "all" (every layout of data/layouts) or a list of ids
worker_counts: [50, 100]
seeds: [0, 1, 2]        # each seed has its role in `split` (train 0, val 1, test 2)
duration_s: 1800
trajectories: first     # record trajectories for: none | first (run of each layout) | all
backend: loky           # joblib backend: loky (local processes) | ray (the cluster extra)
n_jobs: 2
# The simulation's numerical parameters (heatfleet.sim.params.SimParams; m and s):
dt: 0.2                 # time step, dividing one second
neighbor_dist: 3.0      # ORCA: how far away other workers count
max_neighbors: 8        # ORCA: how many of the nearest workers count
time_horizon: 2.0       # ORCA: how far ahead collisions with workers are avoided
time_horizon_obst: 1.0  # ORCA: how far ahead collisions with walls are avoided
arrive_tol: 0.35        # this close to its target's access point a worker has arrived
direct_dist: 1.0        # closer than this a worker walks straight to its target
queue_join_dist: 3.0    # this close to a taken target a worker joins its queue
step_up_dist: 1.0       # this close to its freed target a queue's head starts working
stuck_after_s: 60.0     # a walker without progress this long is a stuck event
temporary_obstacles:    # carts or pallets left in aisles for a while (STAR §1.1)
  rate_per_h: 24.0      # mean arrivals per hour (Poisson; 0: none)
  kind: pallet          # cart | pallet
  size_m: [1.2, 0.8]    # footprint, length x width
  dwell_s: [120, 600]   # seconds one stands, uniform in [min, max]
  max_standing: 4       # at most this many at once (more arrivals are dropped)
  passage_m: 1.2        # free floor kept all around one: workers pass
  aisle_band_m: 2.0     # stand in aisles: at most this beyond half diagonal + passage from walls
  keep_clear_m: 1.0     # floor kept free around access points and the gate
render_seconds: 120     # length of the GIF of the first run
