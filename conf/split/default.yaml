# The one split of recorded runs (heatfleet.split), read by every stage that learns or plans:
# average, costmaps, forecaster, rl and fleet. By simulation seed, on every layout:
train_seeds: [0]      # model training; average heatmaps and cost maps
val_seeds: [1]        # model selection (forecaster validation, RL curriculum promotion)
test_seeds: [2, 3]    # evaluated runs (3: the fleet's 2-h recordings, fleet.run.seed)
# Layouts no model trains or validates on. Their non-test runs only prepare them for operation
# (average heatmap and cost map), as a factory simulates a new layout before running robots.
test_layouts: [wfc_006, wfc_007]
