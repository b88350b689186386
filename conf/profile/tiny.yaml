# @package _global_
# CI: the whole DAG in minutes.
profile_name: tiny
layout:
  count: 2
sim:
  layouts: [star_factory, wfc_000]
  worker_counts: [30]
  duration_s: 240
  out_of_range:
    worker_counts: [30]
  render_seconds: 30
detections:
  use: [zara1]
  max_seconds: 120
  render_seconds: 20
split:
  test_layouts: [wfc_000]
forecast:
  p: 20                    # CI: a short horizon keeps the rolled-out CNN's 20 passes per window cheap
  summary_s: 20
  stride:
    train: 10
    val: 40
    test: 20
  batch_size: 16
  models:
    cnn_rollout: {epochs: 1}
    cnn: {epochs: 1, lr: 1.0e-3}
    stgnn: {epochs: 1, hidden: 8}
    stgnn_unweighted: {epochs: 1, hidden: 8}
    stgnn_transfer: {epochs: 1, hidden: 8}
  real_scenes: [zara1]
  real_stride: 20
rl:
  env:
    max_episode_s: 150
    max_path_m: 50.0
  curriculum:
    workers: [0, 30]
    eval_every: 1000
    eval_episodes: 5
    max_stage_steps: 1500
  train:
    timesteps: 3000
    n_envs: 2
    learning_starts: 500
    buffer_size: 5000
  evaluate:
    episodes: 6
    workers: [30]
    gif_seconds: 30
fleet:
  robots:
    count: 2
  layouts: [star_factory]
  run:
    workers: 30
    duration_s: 420
  gif_start_s: 60
  gif_seconds: 20
