profile_name: small
seed: 0
paths: {external: data/external, data: data, models: models, reports: reports}
layout:
  palette: {floor: '#ffffff', wall: '#3c3c3c', station1: '#e6194b', station2: '#f58231', station3: '#ffe119',
    station4: '#bfef45', station5: '#3cb44b', station6: '#42d4f4', station7: '#4363d8', station8: '#911eb4',
    coffee: '#8b4513', gate: '#00a86b'}
  star_factory:
    id: star_factory
    objects_xml: layouts/seed_factory_objects.xml
    cell_m: 1.0
    bounds: [-50.0, -50.0, 50.0, 50.0]
  samples: [hall, bays, cells]
  count: 8
  model: tiled
  min_aisle_m: 2.0
  door_max_m: 2.5
  min_room_m2: 16.0
  generator: {width_cells: 100, height_cells: 100, cell_m: 1.0, tile_cells: 2, n: 3, symmetry: 8, heuristic: entropy,
    gate_tiles: 5, max_station_cells: 6, max_attempts: 200}
  tiled:
    tileset: factory
    tiles_x: 16
    tiles_y: 16
    gate_tiles: 1
    main_aisles: true
    station_rows: [hall]
    heuristic: entropy
    max_attempts: 400
  constraints:
    stations_per_type: [2, 3]
    coffee_machines: [1, 4]
    min_free_share: 0.6
    worker_radius_m: 0.3
heatmap: {human_radius_m: 0.3, frame_rate_hz: 1.0}
detections:
  cell_m: 0.5
  max_gap_s: 2.0
  max_seconds: null
  render_seconds: 60
  scenes:
    eth: {file: trajectories/eth/obsmat.txt, format: eth-obsmat, frame_period_s: 0.0666666667}
    hotel: {file: trajectories/hotel/obsmat.txt, format: eth-obsmat, frame_period_s: 0.04}
    zara1: {file: trajectories/zara1/crowds_zara01.txt, format: eth-ucy, frame_period_s: 0.04}
    univ: {file: trajectories/univ/students003.txt, format: eth-ucy, frame_period_s: 0.04}
  use: [eth, hotel, zara1]
workers:
  profiles:
    Engineer1:
      share: 0.25
      cycle: [1, 2, 3]
    Engineer2:
      share: 0.25
      cycle: [5, 6, 7, 8]
    Engineer3:
      share: 0.25
      cycle: [4, 3, 6, 8]
    Engineer4:
      share: 0.25
      cycle: [7, 2, 4, 5, 1]
  work_time:
    type1: {dist: normal, mean: 30, sd: 6}
    type2: {dist: normal, mean: 30, sd: 6}
    type3: {dist: normal, mean: 10, sd: 2}
    type4: {dist: normal, mean: 30, sd: 6}
    type5: {dist: normal, mean: 30, sd: 6}
    type6: {dist: normal, mean: 10, sd: 2}
    type7: {dist: normal, mean: 30, sd: 6}
    type8: {dist: normal, mean: 30, sd: 6}
  coffee_probability: 0.1
  coffee_time: {dist: normal, mean: 20, sd: 5}
  speed: {mean: 1.3, sd: 0.15, min: 0.8, max: 1.8}
  radius_m: 0.3
  arrival: {process: uniform, window_s: 200}
split:
  train_seeds: [0]
  val_seeds: [1]
  test_seeds: [2, 3]
  test_layouts: [wfc_006, wfc_007]
sim:
  layouts: all
  worker_counts: [50, 100]
  seeds: [0, 1, 2]
  duration_s: 1800
  trajectories: first
  backend: loky
  n_jobs: 2
  randomize:
    speed_scale: [0.85, 1.15]
    work_time_scale: [0.8, 1.25]
    coffee_probability: [0.05, 0.2]
    coffee_time_scale: [0.75, 1.5]
    arrival_window_s: [120.0, 300.0]
    arrival_process: [uniform, poisson]
    time_horizon: [1.5, 3.0]
    neighbor_dist: [2.5, 4.0]
    max_neighbors: [6, 10]
    queue_join_dist: [2.0, 4.0]
    step_up_dist: [0.75, 1.25]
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
      arrival_process: null
      time_horizon: [3.5, 5.0]
      neighbor_dist: [5.0, 6.0]
      max_neighbors: [12, 16]
      queue_join_dist: [5.0, 6.0]
      step_up_dist: [1.5, 2.0]
  dt: 0.2
  neighbor_dist: 3.0
  max_neighbors: 8
  time_horizon: 2.0
  time_horizon_obst: 1.0
  arrive_tol: 0.35
  direct_dist: 1.0
  queue_join_dist: 3.0
  step_up_dist: 1.0
  stuck_after_s: 60.0
  temporary_obstacles:
    rate_per_h: 24.0
    kind: pallet
    size_m: [1.2, 0.8]
    dwell_s: [120, 600]
    max_standing: 4
    passage_m: 1.2
    aisle_band_m: 2.0
    keep_clear_m: 1.0
  render_seconds: 120
costmap:
  thresholds: [0.01, 0.03, 0.06, 0.12]
  level_costs: [1.0, 2.0, 4.0, 8.0, 16.0]
  robot_radius_m: 0.35
  figures: 3
forecast:
  q: 5
  p: 60
  summary_s: 40
  features: [wall, coffee, workbench]
  target: occupancy
  workers: null
  graph_layout: star_factory
  stride: {train: 5, val: 120, test: 30}
  batch_size: 32
  pattern: {frames: 2, radius: 1, prior_bins: 8, shrink: 2.0, stride: 3}
  train: [cnn_rollout, cnn, stgnn, stgnn_unweighted, stgnn_transfer]
  models:
    cnn_rollout:
      kind: cnn
      scheme: rollout
      q: 3
      dropout: 0.2
      lr: 0.001
      weight_decay: 0.0
      epochs: 6
      schedule: cosine
      patience: 2
      layouts: seen
      every: 2
      crop: 32
      evaluate: [graph, real, out_of_range]
    cnn: {kind: cnn, scheme: direct, q: 3, dropout: 0.2, lr: 0.001, weight_decay: 0.0, epochs: 6, schedule: cosine,
      patience: 2, layouts: seen, every: 2, crop: 32}
    stgnn: {kind: stgnn, edge_mode: learnable, q: 5, hidden: 32, lr: 0.01, weight_decay: 0.05, epochs: 5,
      schedule: cosine, patience: 2, layouts: graph, every: 1, crop: null}
    stgnn_unweighted: {kind: stgnn, edge_mode: none, q: 5, hidden: 32, lr: 0.01, weight_decay: 0.05, epochs: 5,
      schedule: cosine, patience: 2, layouts: graph, every: 1, crop: null}
    stgnn_transfer: {kind: stgnn, edge_mode: transferable, q: 5, hidden: 32, lr: 0.01, weight_decay: 0.05,
      epochs: 3, schedule: cosine, patience: 2, layouts: seen, every: 8, crop: null}
  accelerator: cpu
  devices: 1
  real_scenes: [eth, hotel, zara1]
  real_stride: 5
  evaluate: [graph, held_out, real, out_of_range]
rl:
  env:
    speed_mps: 1.0
    substep_m: 0.25
    goal_radius_m: 0.5
    guidance: costmap
    replan_cost: 20.0
    guidance_layer: distance
    actions: 36
    window_cells: 15
    history_s: 2
    forecast: oracle
    horizons: [2, 5]
    forecaster: stgnn_transfer
    time_factor: 2.5
    slack_s: 30
    max_episode_s: 400
    min_path_m: 10.0
    max_path_m: null
    reward: {progress: 1.0, time: 0.1, occupied: 2.0, near: 0.3, goal: 10.0, bump: 0.1, deviate: 0.05,
      proximity: 0.0, proximity_m: 2.0, entry: 2.0}
  curriculum:
    workers: [0, 50, 100]
    threshold: 0.9
    eval_every: 5000
    eval_episodes: 30
    max_stage_steps: 60000
  train:
    timesteps: 150000
    n_envs: 4
    learning_rate: 0.00025
    buffer_size: 100000
    learning_starts: 2000
    batch_size: 64
    gamma: 0.97
    train_freq: 4
    gradient_steps: 1
    target_update_interval: 10000
    exploration_fraction: 0.2
    exploration_final_eps: 0.05
    features_dim: 128
    channels: [16, 32]
    net_arch: [128]
    threads: 2
    device: cpu
    n_steps: 1
    per_alpha: 0.0
    per_beta: 0.4
  beliefs:
    horizons: [2, 5, 10]
    batch: 4
    n_jobs: 2
  baselines: {occupied_cost: 20.0, horizon_s: 10, replan: recompute}
  evaluate:
    seed: 0
    episodes: 100
    workers: [100]
    gif_seconds: 120
    learned_forecast: true
    n_jobs: 2
fleet:
  tasks:
    rate_per_h: 60
    pairs:
    - [1, 2]
    - [2, 3]
    - [3, 4]
    - [4, 5]
    - [5, 6]
    - [6, 7]
    - [7, 8]
    - [8, 1]
    priority_weights: [1, 2, 4]
    due_s: [300, 600, 1200]
  robots: {count: 3, battery_s: 3600, charge_rate: 4.0, recharge_below: 0.25, resume_above: 0.8, handling_s: 30}
  charger: auto
  yield_s: 5
  follower: agent
  compare: [agent, shortest, costmap, replan]
  urgency:
    follower: shortest
    priorities: [0]
    slack_s: 120
    compare: [agent, costmap]
  layouts: [star_factory, wfc_006]
  run: {workers: 100, seed: 3, duration_s: 7200}
  gif_start_s: 900
  gif_seconds: 120
  n_jobs: 2
serve:
  layout: star_factory
  forecaster: stgnn_transfer
  host: 127.0.0.1
  port: 8765
  token_env: HEATFLEET_TOKEN
  record_dir: null
  segment_s: 60
  robots: 5
  occupied_cost: 20.0
  horizon_s: 10
  follower: replan_learned
  replan: recompute
  threads: 2
  cameras: {file: null, cols: 2, rows: 2, overlap_m: 2.0}
  assembly: {merge_m: 0.5, min_confidence: 0.3, camera_timeout_s: 3.0, max_ahead_s: 30.0, human_radius_m: 0.3}
  limits: {batch_max: 5000, queue_max: 256, body_max_bytes: 2000000}
tracking: {uri: null, experiment: heatfleet}
