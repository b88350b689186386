# The heatfleet DAG. params.yaml is composed from conf/ (DVC's Hydra composition); every stage
# is a thin pipeline/ script around a task function in src/heatfleet/tasks/.
stages:
  samples:
    cmd: python pipeline/samples.py
    deps:
      - pipeline/samples.py
      - src/heatfleet/__init__.py
      - src/heatfleet/cache.py
      - src/heatfleet/config.py
      - src/heatfleet/disks.py
      - src/heatfleet/errors.py
      - src/heatfleet/followers.py
      - src/heatfleet/grid.py
      - src/heatfleet/heatmap/__init__.py
      - src/heatfleet/heatmap/frame.py
      - src/heatfleet/heatmap/temporary.py
      - src/heatfleet/io.py
      - src/heatfleet/layout/__init__.py
      - src/heatfleet/layout/constraints.py
      - src/heatfleet/layout/factory_tiles.py
      - src/heatfleet/layout/generate.py
      - src/heatfleet/layout/objects_xml.py
      - src/heatfleet/layout/picture.py
      - src/heatfleet/layout/regions.py
      - src/heatfleet/layout/samples.py
      - src/heatfleet/layout/tiled.py
      - src/heatfleet/layout/wfc.py
      - src/heatfleet/sim/__init__.py
      - src/heatfleet/sim/params.py
      - src/heatfleet/sim/randomize.py
      - src/heatfleet/sim/profiles.py
      - src/heatfleet/split.py
      - src/heatfleet/tasks/__init__.py
      - src/heatfleet/tasks/layout_setup.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/tasks/samples.py
      - src/heatfleet/tracking.py
      - src/heatfleet/viz.py
      - src/heatfleet/workspace.py
    params:
      - layout.palette
      - layout.samples
      - layout.tiled.tileset
    outs:
      - data/samples
      - reports/samples/samples.png
    metrics:
      - reports/samples/metrics.json:
          cache: false

  layouts:
    cmd: python pipeline/layouts.py
    deps:
      - pipeline/layouts.py
      - data/samples
      - ${paths.external}/${layout.star_factory.objects_xml}
      - src/heatfleet/__init__.py
      - src/heatfleet/cache.py
      - src/heatfleet/config.py
      - src/heatfleet/disks.py
      - src/heatfleet/errors.py
      - src/heatfleet/followers.py
      - src/heatfleet/grid.py
      - src/heatfleet/heatmap/__init__.py
      - src/heatfleet/heatmap/frame.py
      - src/heatfleet/heatmap/temporary.py
      - src/heatfleet/io.py
      - src/heatfleet/lattice.py
      - src/heatfleet/layout/__init__.py
      - src/heatfleet/layout/access.py
      - src/heatfleet/layout/constraints.py
      - src/heatfleet/layout/factory_tiles.py
      - src/heatfleet/layout/from_picture.py
      - src/heatfleet/layout/generate.py
      - src/heatfleet/layout/generate_tiled.py
      - src/heatfleet/layout/objects_xml.py
      - src/heatfleet/layout/picture.py
      - src/heatfleet/layout/raster.py
      - src/heatfleet/layout/regions.py
      - src/heatfleet/layout/stats.py
      - src/heatfleet/layout/tiled.py
      - src/heatfleet/layout/wfc.py
      - src/heatfleet/planning/__init__.py
      - src/heatfleet/planning/costmap.py
      - src/heatfleet/planning/fields.py
      - src/heatfleet/planning/kernel.py
      - src/heatfleet/planning/goals.py
      - src/heatfleet/planning/paths.py
      - src/heatfleet/sim/__init__.py
      - src/heatfleet/sim/params.py
      - src/heatfleet/sim/randomize.py
      - src/heatfleet/sim/profiles.py
      - src/heatfleet/split.py
      - src/heatfleet/tasks/__init__.py
      - src/heatfleet/tasks/layout_setup.py
      - src/heatfleet/tasks/layouts.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/tracking.py
      - src/heatfleet/viz.py
      - src/heatfleet/workspace.py
    params:
      - seed
      - layout
      - paths
    outs:
      - data/pictures
      - reports/layouts/gallery.png
      - reports/layouts/stats.md
      - reports/layouts/detail.json:
          cache: false
    metrics:
      - reports/layouts/metrics.json:
          cache: false

  sim_configs:
    cmd: python pipeline/sim_configs.py
    deps:
      - pipeline/sim_configs.py
      - data/pictures
      - ${paths.external}/${layout.star_factory.objects_xml}
      - src/heatfleet/__init__.py
      - src/heatfleet/cache.py
      - src/heatfleet/config.py
      - src/heatfleet/disks.py
      - src/heatfleet/errors.py
      - src/heatfleet/followers.py
      - src/heatfleet/grid.py
      - src/heatfleet/heatmap/__init__.py
      - src/heatfleet/heatmap/frame.py
      - src/heatfleet/heatmap/parquet.py
      - src/heatfleet/heatmap/temporary.py
      - src/heatfleet/io.py
      - src/heatfleet/layout/__init__.py
      - src/heatfleet/layout/access.py
      - src/heatfleet/layout/constraints.py
      - src/heatfleet/layout/folder.py
      - src/heatfleet/layout/from_picture.py
      - src/heatfleet/layout/generate.py
      - src/heatfleet/layout/objects_xml.py
      - src/heatfleet/layout/picture.py
      - src/heatfleet/layout/raster.py
      - src/heatfleet/layout/regions.py
      - src/heatfleet/layout/wfc.py
      - src/heatfleet/sim/__init__.py
      - src/heatfleet/sim/params.py
      - src/heatfleet/sim/randomize.py
      - src/heatfleet/sim/profiles.py
      - src/heatfleet/split.py
      - src/heatfleet/tasks/__init__.py
      - src/heatfleet/tasks/layout_setup.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/tasks/sim_configs.py
      - src/heatfleet/tracking.py
      - src/heatfleet/viz.py
      - src/heatfleet/workspace.py
    params:
      - layout
      - paths
    outs:
      - data/layouts
      - reports/sim_configs/figures
    metrics:
      - reports/sim_configs/metrics.json:
          cache: false

  workers:
    cmd: python pipeline/workers.py
    deps:
      - pipeline/workers.py
      - src/heatfleet/__init__.py
      - src/heatfleet/cache.py
      - src/heatfleet/config.py
      - src/heatfleet/errors.py
      - src/heatfleet/followers.py
      - src/heatfleet/io.py
      - src/heatfleet/sim/__init__.py
      - src/heatfleet/sim/params.py
      - src/heatfleet/sim/randomize.py
      - src/heatfleet/sim/profiles.py
      - src/heatfleet/split.py
      - src/heatfleet/tasks/__init__.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/tasks/workers.py
      - src/heatfleet/tracking.py
      - src/heatfleet/workspace.py
    params:
      - workers
    outs:
      - data/workers/profiles.yaml
    metrics:
      - reports/workers/metrics.json:
          cache: false

  simulate:
    cmd: python pipeline/simulate.py
    deps:
      - pipeline/simulate.py
      - data/layouts
      - data/workers/profiles.yaml
      - src/heatfleet/__init__.py
      - src/heatfleet/cache.py
      - src/heatfleet/config.py
      - src/heatfleet/disks.py
      - src/heatfleet/errors.py
      - src/heatfleet/followers.py
      - src/heatfleet/grid.py
      - src/heatfleet/lattice.py
      - src/heatfleet/heatmap/__init__.py
      - src/heatfleet/heatmap/average.py
      - src/heatfleet/heatmap/frame.py
      - src/heatfleet/heatmap/parquet.py
      - src/heatfleet/heatmap/temporary.py
      - src/heatfleet/io.py
      - src/heatfleet/layout/__init__.py
      - src/heatfleet/layout/access.py
      - src/heatfleet/layout/constraints.py
      - src/heatfleet/layout/from_picture.py
      - src/heatfleet/layout/generate.py
      - src/heatfleet/layout/objects_xml.py
      - src/heatfleet/layout/picture.py
      - src/heatfleet/layout/raster.py
      - src/heatfleet/layout/regions.py
      - src/heatfleet/layout/wfc.py
      - src/heatfleet/planning/__init__.py
      - src/heatfleet/planning/fields.py
      - src/heatfleet/planning/kernel.py
      - src/heatfleet/planning/goals.py
      - src/heatfleet/sim
      - src/heatfleet/split.py
      - src/heatfleet/tasks/__init__.py
      - src/heatfleet/tasks/layout_setup.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/tasks/simulate.py
      - src/heatfleet/tasks/workers.py
      - src/heatfleet/tracking.py
      - src/heatfleet/viz.py
      - src/heatfleet/workspace.py
    params:
      - sim
    outs:
      - data/heatmaps/sim
      - reports/simulate/figures
      - reports/simulate/detail.json:
          cache: false
    metrics:
      - reports/simulate/metrics.json:
          cache: false

  detections:
    cmd: python pipeline/detections.py
    deps:
      - pipeline/detections.py
      - ${paths.external}/trajectories
      - src/heatfleet/__init__.py
      - src/heatfleet/cache.py
      - src/heatfleet/config.py
      - src/heatfleet/disks.py
      - src/heatfleet/errors.py
      - src/heatfleet/followers.py
      - src/heatfleet/grid.py
      - src/heatfleet/heatmap/__init__.py
      - src/heatfleet/heatmap/average.py
      - src/heatfleet/heatmap/detections.py
      - src/heatfleet/heatmap/frame.py
      - src/heatfleet/heatmap/parquet.py
      - src/heatfleet/heatmap/temporary.py
      - src/heatfleet/io.py
      - src/heatfleet/layout/__init__.py
      - src/heatfleet/layout/objects_xml.py
      - src/heatfleet/sim/__init__.py
      - src/heatfleet/sim/params.py
      - src/heatfleet/sim/randomize.py
      - src/heatfleet/sim/profiles.py
      - src/heatfleet/split.py
      - src/heatfleet/tasks/__init__.py
      - src/heatfleet/tasks/detections.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/tracking.py
      - src/heatfleet/viz.py
      - src/heatfleet/workspace.py
    params:
      - detections
      - heatmap
      - paths
    outs:
      - data/heatmaps/real
      - reports/detections/figures
      - reports/detections/detail.json:
          cache: false
    metrics:
      - reports/detections/metrics.json:
          cache: false

  average:
    cmd: python pipeline/average.py
    deps:
      - pipeline/average.py
      - data/heatmaps/sim
      - src/heatfleet/__init__.py
      - src/heatfleet/cache.py
      - src/heatfleet/config.py
      - src/heatfleet/disks.py
      - src/heatfleet/errors.py
      - src/heatfleet/followers.py
      - src/heatfleet/grid.py
      - src/heatfleet/heatmap/__init__.py
      - src/heatfleet/heatmap/average.py
      - src/heatfleet/heatmap/frame.py
      - src/heatfleet/heatmap/parquet.py
      - src/heatfleet/heatmap/temporary.py
      - src/heatfleet/heatmap/runs.py
      - src/heatfleet/io.py
      - src/heatfleet/layout/__init__.py
      - src/heatfleet/layout/objects_xml.py
      - src/heatfleet/sim/__init__.py
      - src/heatfleet/sim/params.py
      - src/heatfleet/sim/randomize.py
      - src/heatfleet/sim/profiles.py
      - src/heatfleet/split.py
      - src/heatfleet/tasks/__init__.py
      - src/heatfleet/tasks/average.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/tracking.py
      - src/heatfleet/viz.py
      - src/heatfleet/workspace.py
    params:
      - paths
      - split
    outs:
      - data/average
      - reports/average/figures
      - reports/average/detail.json:
          cache: false
    metrics:
      - reports/average/metrics.json:
          cache: false

  costmaps:
    cmd: python pipeline/costmaps.py
    deps:
      - pipeline/costmaps.py
      - data/layouts
      - data/average
      - src/heatfleet/__init__.py
      - src/heatfleet/cache.py
      - src/heatfleet/config.py
      - src/heatfleet/disks.py
      - src/heatfleet/errors.py
      - src/heatfleet/followers.py
      - src/heatfleet/grid.py
      - src/heatfleet/lattice.py
      - src/heatfleet/heatmap/__init__.py
      - src/heatfleet/heatmap/average.py
      - src/heatfleet/heatmap/frame.py
      - src/heatfleet/heatmap/parquet.py
      - src/heatfleet/heatmap/temporary.py
      - src/heatfleet/heatmap/runs.py
      - src/heatfleet/io.py
      - src/heatfleet/layout/__init__.py
      - src/heatfleet/layout/constraints.py
      - src/heatfleet/layout/generate.py
      - src/heatfleet/layout/objects_xml.py
      - src/heatfleet/layout/picture.py
      - src/heatfleet/layout/regions.py
      - src/heatfleet/layout/wfc.py
      - src/heatfleet/planning
      - src/heatfleet/sim/__init__.py
      - src/heatfleet/sim/params.py
      - src/heatfleet/sim/randomize.py
      - src/heatfleet/sim/profiles.py
      - src/heatfleet/split.py
      - src/heatfleet/tasks/__init__.py
      - src/heatfleet/tasks/average.py
      - src/heatfleet/tasks/costmaps.py
      - src/heatfleet/tasks/layout_setup.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/tracking.py
      - src/heatfleet/viz.py
      - src/heatfleet/workspace.py
    params:
      - costmap
      - paths
    outs:
      - data/costmaps
      - reports/costmaps/figures
      - reports/costmaps/detail.json:
          cache: false
    metrics:
      - reports/costmaps/metrics.json:
          cache: false

  forecaster:
    cmd: python pipeline/forecaster.py
    deps:
      - pipeline/forecaster.py
      - data/heatmaps/sim
      - data/heatmaps/real
      - data/layouts
      - src/heatfleet/__init__.py
      - src/heatfleet/cache.py
      - src/heatfleet/config.py
      - src/heatfleet/disks.py
      - src/heatfleet/errors.py
      - src/heatfleet/followers.py
      - src/heatfleet/forecast/__init__.py
      - src/heatfleet/forecast/baselines.py
      - src/heatfleet/forecast/calibration.py
      - src/heatfleet/forecast/data.py
      - src/heatfleet/forecast/evaluate.py
      - src/heatfleet/forecast/features.py
      - src/heatfleet/forecast/figures.py
      - src/heatfleet/forecast/graph.py
      - src/heatfleet/forecast/inference.py
      - src/heatfleet/forecast/groups.py
      - src/heatfleet/forecast/metrics.py
      - src/heatfleet/forecast/models.py
      - src/heatfleet/forecast/pattern.py
      - src/heatfleet/forecast/places.py
      - src/heatfleet/forecast/skill.py
      - src/heatfleet/forecast/report.py
      - src/heatfleet/forecast/results.py
      - src/heatfleet/forecast/module.py
      - src/heatfleet/forecast/tables.py
      - src/heatfleet/forecast/train.py
      - src/heatfleet/forecast/windows.py
      - src/heatfleet/grid.py
      - src/heatfleet/forecast/predict.py
      - src/heatfleet/heatmap/__init__.py
      - src/heatfleet/heatmap/frame.py
      - src/heatfleet/heatmap/parquet.py
      - src/heatfleet/heatmap/temporary.py
      - src/heatfleet/heatmap/runs.py
      - src/heatfleet/io.py
      - src/heatfleet/layout/__init__.py
      - src/heatfleet/layout/objects_xml.py
      - src/heatfleet/lattice.py
      - src/heatfleet/layout/access.py
      - src/heatfleet/layout/constraints.py
      - src/heatfleet/layout/from_picture.py
      - src/heatfleet/layout/generate.py
      - src/heatfleet/layout/picture.py
      - src/heatfleet/layout/raster.py
      - src/heatfleet/layout/regions.py
      - src/heatfleet/layout/stats.py
      - src/heatfleet/layout/wfc.py
      - src/heatfleet/planning/__init__.py
      - src/heatfleet/planning/costmap.py
      - src/heatfleet/planning/fields.py
      - src/heatfleet/planning/kernel.py
      - src/heatfleet/planning/goals.py
      - src/heatfleet/planning/paths.py
      - src/heatfleet/sim/__init__.py
      - src/heatfleet/sim/params.py
      - src/heatfleet/sim/randomize.py
      - src/heatfleet/sim/profiles.py
      - src/heatfleet/split.py
      - src/heatfleet/tasks/__init__.py
      - src/heatfleet/tasks/forecaster.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/tracking.py
      - src/heatfleet/viz.py
      - src/heatfleet/workspace.py
    params:
      - seed
      - split
      - forecast
    outs:
      - models/forecaster
      - reports/forecast/evaluation.json
      - reports/forecast/tables.md:
          cache: false
      - reports/forecast/figures
      - reports/forecast/detail.json:
          cache: false
    metrics:
      - reports/forecast/metrics.json:
          cache: false


  beliefs:
    cmd: python pipeline/beliefs.py
    deps:
      - pipeline/beliefs.py
      - data/layouts
      - data/costmaps
      - data/heatmaps/sim
      - models/forecaster
      - src/heatfleet/__init__.py
      - src/heatfleet/cache.py
      - src/heatfleet/config.py
      - src/heatfleet/disks.py
      - src/heatfleet/errors.py
      - src/heatfleet/followers.py
      - src/heatfleet/forecast/__init__.py
      - src/heatfleet/forecast/features.py
      - src/heatfleet/forecast/graph.py
      - src/heatfleet/forecast/inference.py
      - src/heatfleet/forecast/calibration.py
      - src/heatfleet/forecast/models.py
      - src/heatfleet/forecast/module.py
      - src/heatfleet/forecast/predict.py
      - src/heatfleet/forecast/windows.py
      - src/heatfleet/grid.py
      - src/heatfleet/lattice.py
      - src/heatfleet/heatmap/__init__.py
      - src/heatfleet/heatmap/frame.py
      - src/heatfleet/heatmap/parquet.py
      - src/heatfleet/heatmap/temporary.py
      - src/heatfleet/heatmap/runs.py
      - src/heatfleet/io.py
      - src/heatfleet/layout/__init__.py
      - src/heatfleet/layout/objects_xml.py
      - src/heatfleet/planning/__init__.py
      - src/heatfleet/planning/costmap.py
      - src/heatfleet/planning/fields.py
      - src/heatfleet/planning/kernel.py
      - src/heatfleet/planning/repair.py
      - src/heatfleet/planning/goals.py
      - src/heatfleet/planning/paths.py
      - src/heatfleet/rl
      - src/heatfleet/sim/__init__.py
      - src/heatfleet/sim/params.py
      - src/heatfleet/sim/randomize.py
      - src/heatfleet/sim/profiles.py
      - src/heatfleet/split.py
      - src/heatfleet/tasks/__init__.py
      - src/heatfleet/tasks/beliefs.py
      - src/heatfleet/tasks/rl.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/tracking.py
      - src/heatfleet/viz.py
      - src/heatfleet/workspace.py
    params:
      - seed
      - split
      - rl.beliefs
      - rl.env.forecast
      - rl.env.forecaster
      - rl.curriculum.workers
      - rl.evaluate.workers
    outs:
      - data/beliefs:
          cache: false
    metrics:
      - reports/beliefs/metrics.json:
          cache: false

  rl:
    cmd: python pipeline/rl.py
    deps:
      - pipeline/rl.py
      - data/layouts
      - data/costmaps
      - data/heatmaps/sim
      - data/beliefs
      - models/forecaster
      - src/heatfleet/__init__.py
      - src/heatfleet/cache.py
      - src/heatfleet/config.py
      - src/heatfleet/disks.py
      - src/heatfleet/errors.py
      - src/heatfleet/followers.py
      - src/heatfleet/forecast/__init__.py
      - src/heatfleet/forecast/features.py
      - src/heatfleet/forecast/graph.py
      - src/heatfleet/forecast/inference.py
      - src/heatfleet/forecast/calibration.py
      - src/heatfleet/forecast/models.py
      - src/heatfleet/forecast/module.py
      - src/heatfleet/forecast/predict.py
      - src/heatfleet/forecast/windows.py
      - src/heatfleet/grid.py
      - src/heatfleet/lattice.py
      - src/heatfleet/heatmap/__init__.py
      - src/heatfleet/heatmap/frame.py
      - src/heatfleet/heatmap/parquet.py
      - src/heatfleet/heatmap/temporary.py
      - src/heatfleet/heatmap/runs.py
      - src/heatfleet/io.py
      - src/heatfleet/layout/__init__.py
      - src/heatfleet/layout/objects_xml.py
      - src/heatfleet/planning/__init__.py
      - src/heatfleet/planning/costmap.py
      - src/heatfleet/planning/fields.py
      - src/heatfleet/planning/kernel.py
      - src/heatfleet/planning/repair.py
      - src/heatfleet/planning/goals.py
      - src/heatfleet/planning/paths.py
      - src/heatfleet/rl
      - src/heatfleet/sim/__init__.py
      - src/heatfleet/sim/params.py
      - src/heatfleet/sim/randomize.py
      - src/heatfleet/sim/profiles.py
      - src/heatfleet/split.py
      - src/heatfleet/tasks/__init__.py
      - src/heatfleet/tasks/rl.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/tracking.py
      - src/heatfleet/viz.py
      - src/heatfleet/workspace.py
    params:
      - seed
      - split
      - rl
    outs:
      - models/rl
      - reports/rl/evaluation.json
      - reports/rl/table.md:
          cache: false
      - reports/rl/figures
      - reports/rl/detail.json:
          cache: false
    metrics:
      - reports/rl/metrics.json:
          cache: false

  fleet_runs:
    cmd: python pipeline/fleet_runs.py
    deps:
      - pipeline/fleet_runs.py
      - data/layouts
      - data/workers/profiles.yaml
      - src/heatfleet/__init__.py
      - src/heatfleet/cache.py
      - src/heatfleet/config.py
      - src/heatfleet/disks.py
      - src/heatfleet/errors.py
      - src/heatfleet/followers.py
      - src/heatfleet/grid.py
      - src/heatfleet/lattice.py
      - src/heatfleet/heatmap/__init__.py
      - src/heatfleet/heatmap/average.py
      - src/heatfleet/heatmap/frame.py
      - src/heatfleet/heatmap/parquet.py
      - src/heatfleet/heatmap/temporary.py
      - src/heatfleet/io.py
      - src/heatfleet/layout/__init__.py
      - src/heatfleet/layout/access.py
      - src/heatfleet/layout/constraints.py
      - src/heatfleet/layout/from_picture.py
      - src/heatfleet/layout/generate.py
      - src/heatfleet/layout/objects_xml.py
      - src/heatfleet/layout/picture.py
      - src/heatfleet/layout/raster.py
      - src/heatfleet/layout/regions.py
      - src/heatfleet/layout/wfc.py
      - src/heatfleet/planning/__init__.py
      - src/heatfleet/planning/fields.py
      - src/heatfleet/planning/kernel.py
      - src/heatfleet/planning/goals.py
      - src/heatfleet/sim
      - src/heatfleet/split.py
      - src/heatfleet/tasks/__init__.py
      - src/heatfleet/tasks/fleet_runs.py
      - src/heatfleet/tasks/layout_setup.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/tasks/simulate.py
      - src/heatfleet/tasks/workers.py
      - src/heatfleet/tracking.py
      - src/heatfleet/viz.py
      - src/heatfleet/workspace.py
    params:
      - fleet.layouts
      - fleet.run
      - sim
    outs:
      - data/heatmaps/fleet
      - reports/fleet_runs/detail.json:
          cache: false
    metrics:
      - reports/fleet_runs/metrics.json:
          cache: false

  fleet:
    cmd: python pipeline/fleet.py
    deps:
      - pipeline/fleet.py
      - data/layouts
      - data/costmaps
      - data/heatmaps/fleet
      - models/rl
      - models/forecaster
      - src/heatfleet/__init__.py
      - src/heatfleet/cache.py
      - src/heatfleet/config.py
      - src/heatfleet/disks.py
      - src/heatfleet/errors.py
      - src/heatfleet/fleet
      - src/heatfleet/followers.py
      - src/heatfleet/forecast/__init__.py
      - src/heatfleet/forecast/features.py
      - src/heatfleet/forecast/graph.py
      - src/heatfleet/forecast/inference.py
      - src/heatfleet/forecast/calibration.py
      - src/heatfleet/forecast/models.py
      - src/heatfleet/forecast/module.py
      - src/heatfleet/forecast/predict.py
      - src/heatfleet/forecast/windows.py
      - src/heatfleet/grid.py
      - src/heatfleet/lattice.py
      - src/heatfleet/heatmap/__init__.py
      - src/heatfleet/heatmap/frame.py
      - src/heatfleet/heatmap/parquet.py
      - src/heatfleet/heatmap/temporary.py
      - src/heatfleet/heatmap/runs.py
      - src/heatfleet/io.py
      - src/heatfleet/layout/__init__.py
      - src/heatfleet/layout/objects_xml.py
      - src/heatfleet/planning/__init__.py
      - src/heatfleet/planning/costmap.py
      - src/heatfleet/planning/fields.py
      - src/heatfleet/planning/kernel.py
      - src/heatfleet/planning/repair.py
      - src/heatfleet/planning/goals.py
      - src/heatfleet/planning/paths.py
      - src/heatfleet/rl/__init__.py
      - src/heatfleet/rl/agent.py
      - src/heatfleet/rl/baselines.py
      - src/heatfleet/rl/beliefs.py
      - src/heatfleet/rl/curriculum.py
      - src/heatfleet/rl/dqn.py
      - src/heatfleet/rl/env.py
      - src/heatfleet/rl/evaluate.py
      - src/heatfleet/rl/features.py
      - src/heatfleet/rl/motion.py
      - src/heatfleet/rl/render.py
      - src/heatfleet/rl/replay.py
      - src/heatfleet/rl/scenario.py
      - src/heatfleet/rl/train.py
      - src/heatfleet/sim/__init__.py
      - src/heatfleet/sim/params.py
      - src/heatfleet/sim/randomize.py
      - src/heatfleet/sim/profiles.py
      - src/heatfleet/split.py
      - src/heatfleet/tasks/__init__.py
      - src/heatfleet/tasks/fleet.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/tracking.py
      - src/heatfleet/viz.py
      - src/heatfleet/workspace.py
    params:
      - seed
      - split
      - fleet
      - rl
    outs:
      - reports/fleet/tasks
      - reports/fleet/evaluation.json
      - reports/fleet/table.md:
          cache: false
      - reports/fleet/figures
      - reports/fleet/detail.json:
          cache: false
    metrics:
      - reports/fleet/metrics.json:
          cache: false

  report:
    cmd: python pipeline/report.py
    deps:
      - pipeline/report.py
      - docs/BENCHMARKS.md
      - reports/samples/samples.png
      - reports/layouts/gallery.png
      - reports/sim_configs/figures
      - reports/simulate/figures
      - reports/detections/figures
      - reports/average/figures
      - reports/costmaps/figures
      - reports/forecast/tables.md
      - reports/forecast/figures
      - reports/rl/evaluation.json
      - reports/rl/table.md
      - reports/rl/figures
      - reports/fleet/evaluation.json
      - reports/fleet/table.md
      - reports/fleet/figures
      - src/heatfleet/__init__.py
      - src/heatfleet/cache.py
      - src/heatfleet/config.py
      - src/heatfleet/errors.py
      - src/heatfleet/followers.py
      - src/heatfleet/io.py
      - src/heatfleet/report.py
      - src/heatfleet/sim/__init__.py
      - src/heatfleet/sim/params.py
      - src/heatfleet/sim/randomize.py
      - src/heatfleet/sim/profiles.py
      - src/heatfleet/split.py
      - src/heatfleet/tasks/__init__.py
      - src/heatfleet/tasks/report.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/tracking.py
      - src/heatfleet/workspace.py
    params:
      - profile_name
    outs:
      - reports/index.html:
          cache: false
      - reports/report/rl_validation.csv:
          cache: false
      - reports/report/fleet_kpis.csv:
          cache: false
    metrics:
      - reports/report/metrics.json:
          cache: false

# `dvc plots show` (or `dvc plots diff` across experiments): the RL validation curve and the
# fleet KPIs as data plots, the layouts gallery as an image. Images inside a folder output
# (reports/rl/figures, …) are not listed: DVC would look the folder up in a cache a fresh clone
# lacks, and experiments of part of the DAG (`dvc exp run layouts`) would fail; the report page
# shows them.
plots:
  - RL validation success over training:
      template: linear
      x: step
      y:
        reports/report/rl_validation.csv: success
  - RL validation exposure over training:
      template: linear
      x: step
      y:
        reports/report/rl_validation.csv: exposure
  - Fleet on-time rate per layout and follower:
      template: bar_horizontal
      x: on_time_rate
      y:
        reports/report/fleet_kpis.csv: case
  - Fleet exposure per task per layout and follower:
      template: bar_horizontal
      x: exposure_per_task
      y:
        reports/report/fleet_kpis.csv: case
  - reports/layouts/gallery.png
