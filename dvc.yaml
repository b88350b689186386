# The heatfleet DAG. params.yaml is composed from conf/ (DVC's Hydra composition); every stage
# is a thin pipeline/ script around a task function in src/heatfleet/tasks/.
stages:
  samples:
    cmd: python pipeline/samples.py
    deps:
      - pipeline/samples.py
      - src/heatfleet/tasks/samples.py
      - src/heatfleet/tasks/layout_setup.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/layout/samples.py
      - src/heatfleet/layout/picture.py
      - src/heatfleet/viz.py
    params:
      - layout.palette
      - layout.samples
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
      - src/heatfleet/tasks/layouts.py
      - src/heatfleet/tasks/layout_setup.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/grid.py
      - src/heatfleet/layout
      - src/heatfleet/viz.py
    params:
      - seed
      - layout
    outs:
      - data/pictures
      - reports/layouts/gallery.png
    metrics:
      - reports/layouts/metrics.json:
          cache: false

  sim_configs:
    cmd: python pipeline/sim_configs.py
    deps:
      - pipeline/sim_configs.py
      - data/pictures
      - src/heatfleet/tasks/sim_configs.py
      - src/heatfleet/tasks/layout_setup.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/grid.py
      - src/heatfleet/layout
      - src/heatfleet/heatmap/parquet.py
      - src/heatfleet/viz.py
      - ${paths.shared}/${layout.seed.objects_xml}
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
      - src/heatfleet/tasks/workers.py
      - src/heatfleet/sim/profiles.py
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
      - src/heatfleet/tasks/simulate.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/sim
      - src/heatfleet/planning
      - src/heatfleet/layout
      - src/heatfleet/grid.py
      - src/heatfleet/heatmap
    params:
      - sim
    outs:
      - data/heatmaps/sim
      - reports/simulate/figures
    metrics:
      - reports/simulate/metrics.json:
          cache: false

  detections:
    cmd: python pipeline/detections.py
    deps:
      - pipeline/detections.py
      - src/heatfleet/tasks/detections.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/grid.py
      - src/heatfleet/heatmap
      - src/heatfleet/viz.py
      - ${paths.shared}/data/trajectories
    params:
      - detections
      - heatmap
      - paths
    outs:
      - data/heatmaps/real
      - reports/detections/figures
    metrics:
      - reports/detections/metrics.json:
          cache: false

  average:
    cmd: python pipeline/average.py
    deps:
      - pipeline/average.py
      - data/heatmaps/real
      - data/heatmaps/sim
      - src/heatfleet/tasks/average.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/heatmap
      - src/heatfleet/viz.py
    params:
      - paths
    outs:
      - data/average
      - reports/average/figures
    metrics:
      - reports/average/metrics.json:
          cache: false

  costmaps:
    cmd: python pipeline/costmaps.py
    deps:
      - pipeline/costmaps.py
      - data/layouts
      - data/average
      - src/heatfleet/tasks/costmaps.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/planning
      - src/heatfleet/grid.py
      - src/heatfleet/heatmap/average.py
      - src/heatfleet/viz.py
    params:
      - costmap
      - paths
    outs:
      - data/costmaps
      - reports/costmaps/figures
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
      - src/heatfleet/tasks/forecaster.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/forecast
      - src/heatfleet/grid.py
      - src/heatfleet/heatmap
      - src/heatfleet/tracking.py
      - src/heatfleet/viz.py
    params:
      - seed
      - forecast
    outs:
      - models/forecaster
      - reports/forecast/evaluation.json
      - reports/forecast/tables.md:
          cache: false
      - reports/forecast/figures
    metrics:
      - reports/forecast/metrics.json:
          cache: false

  rl:
    cmd: python pipeline/rl.py
    deps:
      - pipeline/rl.py
      - data/layouts
      - data/costmaps
      - data/heatmaps/sim
      - models/forecaster
      - src/heatfleet/tasks/rl.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/rl
      - src/heatfleet/planning
      - src/heatfleet/forecast
      - src/heatfleet/grid.py
      - src/heatfleet/heatmap
      - src/heatfleet/tracking.py
      - src/heatfleet/viz.py
    params:
      - seed
      - rl
    outs:
      - models/rl
      - reports/rl/evaluation.json
      - reports/rl/table.md:
          cache: false
      - reports/rl/figures
    metrics:
      - reports/rl/metrics.json:
          cache: false

  fleet_runs:
    cmd: python pipeline/fleet_runs.py
    deps:
      - pipeline/fleet_runs.py
      - data/layouts
      - data/workers/profiles.yaml
      - src/heatfleet/tasks/fleet_runs.py
      - src/heatfleet/tasks/simulate.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/sim
      - src/heatfleet/planning
      - src/heatfleet/layout
      - src/heatfleet/grid.py
      - src/heatfleet/heatmap
    params:
      - fleet.layouts
      - fleet.run
      - sim
    outs:
      - data/heatmaps/fleet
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
      - src/heatfleet/tasks/fleet.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/fleet
      - src/heatfleet/rl
      - src/heatfleet/planning
      - src/heatfleet/forecast
      - src/heatfleet/grid.py
      - src/heatfleet/heatmap
      - src/heatfleet/viz.py
    params:
      - seed
      - fleet
      - rl
    outs:
      - reports/fleet/tasks
      - reports/fleet/evaluation.json
      - reports/fleet/table.md:
          cache: false
      - reports/fleet/figures
    metrics:
      - reports/fleet/metrics.json:
          cache: false

  report:
    cmd: python pipeline/report.py
    deps:
      - pipeline/report.py
      - src/heatfleet/report.py
      - src/heatfleet/tasks/report.py
      - src/heatfleet/tasks/runner.py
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
# fleet KPIs as data plots, the stages' key figures as images.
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
  - reports/rl/figures/learning_curves.png
  - reports/rl/figures/policies.png
  - reports/fleet/figures/kpis.png
  - reports/layouts/gallery.png
