# RL robot path follower (workflow step 10, STAR §5.3): Double DQN with a curriculum over
# worker counts, against planning baselines (a)-(d) on held-out layouts and runs.
env:
  speed_mps: 1.0          # robot speed; one step is one heatmap frame (1 s)
  substep_m: 0.25         # moves are cut into sub-steps this long (no corner cutting)
  goal_radius_m: 0.5
  guidance: costmap       # the field followed: costmap (average-heatmap cost map, STAR §5.2-5.3) | obstacles | replan ((c)'s, renewed every second)
  replan_cost: 20.0       # replan guidance: cost per worker in a cell (half of it next to one), as baselines.occupied_cost
  guidance_layer: distance   # the observation's guidance layer: distance (the field relative to the robot) | path (its cells)
  actions: 36             # headings to choose among besides stop: 36 (every 10 deg) | 4 (every 90 deg, STAR's first agent)
  window_cells: 15        # egocentric map window, cells a side, rotated to the guidance direction
  history_s: 2            # past heatmaps in the observation beside the current one (STAR: the previous heatmaps)
  forecast: oracle        # forecast layers: oracle (the recording's t+h frames, STAR step 10b) | learned | none
  horizons: [2, 5]        # seconds ahead of each forecast layer
  forecaster: stgnn_transfer   # models/forecaster/<name>.pt when forecast: learned (runs on any layout)
  time_factor: 2.5        # an episode ends after time_factor x the shortest time + slack_s
  slack_s: 30
  max_episode_s: 400
  min_path_m: 10.0        # start-goal pairs at least this far apart (obstacle-only path)
  max_path_m: null
  reward:
    progress: 1.0         # per metre of progress along the distance field
    time: 0.1             # per second
    occupied: 2.0         # per worker in the robot's cell, per second
    near: 0.3             # per worker in the 8 cells around it, per second
    goal: 10.0
    bump: 0.1             # per move cut short by an obstacle
    deviate: 0.05         # per 10 degrees of heading away from the guidance (smooth driving)
    proximity: 0.0        # per worker within proximity_m, weighted 1 - d / proximity_m (0: off)
    proximity_m: 2.0
    entry: 2.0            # on entering a cell: x its first forecast layer's belief (0: off; 2.0 since 2026-12-24)
curriculum:
  workers: [0, 50, 100]   # stages; 0 = no workers, others use runs recorded with that count
  threshold: 0.9          # promote when the evaluation success rate reaches this
  eval_every: 5000        # environment steps between evaluations
  eval_episodes: 30
  max_stage_steps: 60000  # promote anyway after this many steps in a stage (reported)
train:
  timesteps: 150000
  n_envs: 4
  learning_rate: 2.5e-4
  buffer_size: 100000
  learning_starts: 2000
  batch_size: 64
  gamma: 0.97
  train_freq: 4
  gradient_steps: 1
  target_update_interval: 10000   # environment steps (~600 gradient steps here)
  exploration_fraction: 0.2
  exploration_final_eps: 0.05
  features_dim: 128
  channels: [16, 32]
  net_arch: [128]
  threads: 2             # torch threads while training (evaluation jobs: one each); 2 trains ~16 % faster here
  device: cpu            # torch device of the Q-network: cpu | cuda | auto (SB3)
  n_steps: 1             # n-step returns (heatfleet.rl.replay; 1: SB3's one-step targets)
  per_alpha: 0.0         # prioritised replay's exponent (0: uniform replay)
  per_beta: 0.4          # its importance-sampling exponent at the start, annealed to 1
beliefs:                  # stage beliefs: the learned forecaster's beliefs for every second of the replayed runs
  horizons: [2, 5, 10]    # kept horizons (s): env.horizons must be among them; replanner (e) reads all
  batch: 4                # histories per forecaster call (4: fastest here, the STGNN engine skips
                          # the nodes far from every history's workers)
  n_jobs: 2               # runs in parallel processes
baselines:
  occupied_cost: 20.0     # (c), (d): added cost per worker in a cell (and half of it next to one)
  horizon_s: 10           # (d), (e): forecasts up to this far ahead, by arrival time
  replan: recompute       # (c)-(e) every second: recompute (settled around the robot) | repair (from the second before); same values, see docs/BENCHMARKS.md
evaluate:
  seed: 0                 # draws the evaluation episodes (training seeds apart: every seed plays the same ones)
  episodes: 100           # per evaluation group
  workers: [100]
  gif_seconds: 120
  learned_forecast: true  # also play the agent with the learned forecaster's layers (rl.env.forecaster)
  n_jobs: 2               # evaluation jobs (per group: learned layers; the other policies) in parallel processes
