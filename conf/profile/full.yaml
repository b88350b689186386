# @package _global_
# STAR's scale at STAR's 1 m cells (many layouts, 2 h runs, up to 100 workers), GPU and cluster
# for the later stages; the forecaster is sized to train in under 2 h on one GPU (an estimate:
# docs/full-profile.md gives the sizes, the arithmetic and every departure from STAR's).
profile_name: full
sim:
  worker_counts: [25, 50, 100]
  seeds: [0, 1, 2]
  duration_s: 7200
  trajectories: none
layout:
  count: 200                # at the defaults' 1 m cells (conf/layout/default.yaml), as STAR's factory
detections:
  use: [eth, hotel, zara1, univ]
  render_seconds: 120
split:
  test_layouts: [wfc_190, wfc_191, wfc_192, wfc_193, wfc_194, wfc_195, wfc_196, wfc_197, wfc_198, wfc_199]
forecast:
  # Sized to train and evaluate in about 1.5 h on one GPU (estimated, not measured:
  # benchmarks/full_profile.py, docs/full-profile.md); STAR's sizes unless said otherwise.
  workers: [50, 100]        # STAR's worker counts (its Tables 2-3); 25 is simulated for RL only
  stride:
    train: 1                # every second of a run starts a training window, as STAR's
    val: 300                # validation after every epoch and calibration: 24 windows a run
    test: 300               # 24 test windows a run (the evaluation runs on the CPU)
  models:
    cnn_rollout: {epochs: 5, every: 200, crop: null}   # STAR's scheme on whole grids; 5 epochs at 1e-3, not 100 at 1e-4
    cnn: {epochs: 5, every: 200, crop: null}           # 13 752 windows an epoch over the 191 seen layouts
    stgnn: {hidden: 256, evaluate: [graph]}            # STAR's: 256 hidden, 5 epochs, every second of its factory's runs
    stgnn_unweighted: {hidden: 256, evaluate: [graph]}
    stgnn_transfer: {hidden: 256, epochs: 5, every: 500}   # 5 539 windows an epoch over the seen layouts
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
