# @package _global_
# STAR's scale (many layouts, 2 h runs, 100 workers); GPU and cluster for later stages.
profile_name: full
sim:
  worker_counts: [25, 50, 100]
  seeds: [0, 1, 2]
  duration_s: 7200
  trajectories: none
layout:
  star_factory:
    cell_m: 0.5
  count: 200
  generator:
    width_cells: 200
    height_cells: 200
    cell_m: 0.5
    tile_cells: 4
    max_station_cells: 12
detections:
  use: [eth, hotel, zara1, univ]
  render_seconds: 120
split:
  test_layouts: [wfc_190, wfc_191, wfc_192, wfc_193, wfc_194, wfc_195, wfc_196, wfc_197, wfc_198, wfc_199]
forecast:
  stride:
    train: 1
    val: 10
    test: 5
  models:
    cnn: {epochs: 100, lr: 1.0e-4, every: 1}   # STAR's 100 epochs at 1e-4
    stgnn: {hidden: 256}    # STAR's 256 hidden units, 5 epochs
    stgnn_unweighted: {hidden: 256}
    stgnn_transfer: {hidden: 256, epochs: 5, every: 1}
  accelerator: auto         # a GPU when there is one
  real_scenes: [eth, hotel, zara1, univ]
rl:
  curriculum:
    workers: [0, 25, 50, 100]
    eval_episodes: 50
    eval_every: 20000
    max_stage_steps: 500000
  train:
    timesteps: 2000000
    buffer_size: 500000
    n_envs: 8
    device: auto            # the Q-network on a GPU when there is one
  evaluate:
    episodes: 200
    workers: [25, 50, 100]
fleet:
  robots:
    count: 6
  compare: [agent, shortest, costmap, replan, replan_oracle]
  layouts: [star_factory, wfc_190, wfc_191, wfc_192, wfc_193, wfc_194]
