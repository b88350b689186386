# Heatmap forecasters (workflow step 7, STAR §4): q past seconds -> p future seconds.
q: 5                       # history length (s) of the dataset; each model reads its last `q`
p: 60                      # horizon (s): STAR's CNN tables go to 60 s
summary_s: 40              # means (summaries, tables, targets) over the first 40 s: STAR's STGNN horizon
features: [wall, coffee, workbench]   # contextual per-cell features (STAR §4.3.7)
target: occupancy          # occupancy (count > 0, as STAR) | counts
workers: null              # keep only runs with these worker counts (null: all)
graph_layout: star_factory # the layout whose graph the per-edge STGNN variants learn (STAR §4.3)
stride:                    # window stride (s) per split
  train: 5
  val: 120
  test: 30
batch_size: 32
pattern:                   # the local-pattern reference: a cell's next seconds looked up from the
  frames: 2                # occupancy of its 3x3 neighbourhood (radius 1) in the last 2 frames
  radius: 1                # and its prior's bin (8 quantiles); shrunk towards the prior with the
  prior_bins: 8            # weight of 2 observations; training frames every 3 s
  shrink: 2.0
  stride: 3
train: [cnn_rollout, cnn, stgnn, stgnn_unweighted, stgnn_transfer]   # the models the stage trains
# Every model keeps the weights of its epoch with the lowest validation loss; `patience` stops
# training after that many epochs without a better one; `schedule: cosine` anneals the rate.
models:
  cnn_rollout:             # STAR §4.2's scheme: a one-step CNN on a 3-s window, rolled out on its own beliefs
    kind: cnn
    scheme: rollout
    q: 3
    dropout: 0.2
    lr: 1.0e-3
    weight_decay: 0.0
    epochs: 6
    schedule: cosine
    patience: 2
    layouts: seen
    every: 2
    crop: 32
    evaluate: [graph, real, out_of_range]  # 60 network passes per window: held-out layouts would cost ~10 min here
  cnn:                     # the same network with one multi-horizon head (STAR trains 100 epochs at 1e-4)
    kind: cnn
    scheme: direct
    q: 3
    dropout: 0.2
    lr: 1.0e-3             # 6 epochs on CPU need the larger step
    weight_decay: 0.0
    epochs: 6
    schedule: cosine
    patience: 2
    layouts: seen          # every layout with training runs
    every: 2               # every 2nd training window per epoch
    crop: 32               # train on random 32x32 windows (fully convolutional: predicts whole grids)
  stgnn:                   # STAR §4.3: A3T-GCN, one learnable weight per directed edge
    kind: stgnn
    edge_mode: learnable
    q: 5
    hidden: 32             # STAR uses 256 (the full profile); 32 keeps CPU training short
    lr: 0.01
    weight_decay: 0.05      # STAR's L2, decoupled (AdamW)
    epochs: 5
    schedule: cosine
    patience: 2
    layouts: graph         # its weights belong to graph_layout's graph
    every: 1
    crop: null
  stgnn_unweighted:        # STAR Table 4's comparison: the same model on an unweighted graph
    kind: stgnn
    edge_mode: none
    q: 5
    hidden: 32
    lr: 0.01
    weight_decay: 0.05      # STAR's L2, decoupled (AdamW)
    epochs: 5
    schedule: cosine
    patience: 2
    layouts: graph
    every: 1
    crop: null
  stgnn_transfer:          # weights shared per direction, conditioned on the cells' features
    kind: stgnn
    edge_mode: transferable
    q: 5
    hidden: 32
    lr: 0.01
    weight_decay: 0.05      # STAR's L2, decoupled (AdamW)
    epochs: 3
    schedule: cosine
    patience: 2
    layouts: seen
    every: 8
    crop: null
accelerator: cpu           # cpu | gpu | auto (Lightning)
devices: 1
real_scenes: [eth, hotel, zara1]   # zero-shot evaluation on data/heatmaps/real/<scene>
real_stride: 5
# test sets: graph (graph_layout's test runs), held_out (test_layouts), real (real_scenes, zero-shot),
# out_of_range (sim.out_of_range's runs: behaviour outside every training run's ranges)
evaluate: [graph, held_out, real, out_of_range]
