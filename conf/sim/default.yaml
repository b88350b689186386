# Crowd simulation runs (workflow step 6): layouts x worker counts x seeds.
layouts: all            # "all" (every layout of data/layouts) or a list of ids
worker_counts: [50, 100]
seeds: [0, 1, 2]        # each seed has its role in `split` (train 0, val 1, test 2)
duration_s: 1800
trajectories: first     # record trajectories for: none | first (run of each layout) | all
backend: loky           # joblib backend: loky (local processes) | ray (the cluster extra)
n_jobs: 2
# Behaviour varied per run (heatfleet.sim.randomize, docs/simulation.md): each run draws its
# value of every quantity uniformly from [min, max] (a key set to null keeps today's value;
# randomize: null turns it all off). Scales multiply the worker profiles' values.
randomize:
  speed_scale: [0.85, 1.15]        # walking speed (mean, sd, bounds)
  work_time_scale: [0.8, 1.25]     # work times at stations
  coffee_probability: [0.05, 0.2]
  coffee_time_scale: [0.75, 1.5]
  arrival_window_s: [120.0, 300.0]
  arrival_process: [uniform, poisson]
  time_horizon: [1.5, 3.0]         # ORCA
  neighbor_dist: [2.5, 4.0]        # ORCA
  max_neighbors: [6, 10]           # ORCA
  queue_join_dist: [2.0, 4.0]      # queueing at a taken station
  step_up_dist: [0.75, 1.25]
# Extra runs whose behaviour lies outside every training range (needs randomize), for the
# forecaster's out_of_range test group; their seeds have no role in `split`, so no stage
# trains, selects or plans on them.
out_of_range:
  layouts: [star_factory]
  worker_counts: [50, 100]
  seeds: [4]
  ranges:
    speed_scale: [0.6, 0.75]
    work_time_scale: [1.5, 2.0]
    coffee_probability: [0.3, 0.4]
    coffee_time_scale: [2.0, 3.0]
    arrival_window_s: [30.0, 90.0]
    arrival_process: null          # drawn as in training
    time_horizon: [3.5, 5.0]
    neighbor_dist: [5.0, 6.0]
    max_neighbors: [12, 16]
    queue_join_dist: [5.0, 6.0]
    step_up_dist: [1.5, 2.0]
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
