# The heatfleet DAG. params.yaml is composed from conf/ (DVC's Hydra composition); every stage
# is a thin pipeline/ script around a task function in src/heatfleet/tasks/.
stages:
  seed_layout:
    cmd: python pipeline/seed_layout.py
    deps:
      - pipeline/seed_layout.py
      - src/heatfleet/tasks/seed_layout.py
      - src/heatfleet/tasks/runner.py
      - src/heatfleet/grid.py
      - src/heatfleet/layout
      - src/heatfleet/heatmap/parquet.py
      - src/heatfleet/viz.py
      - ${paths.shared}/${layout.objects_xml}
    params:
      - layout
      - paths
    outs:
      - data/layouts/${layout.id}
      - reports/seed_layout/layout.png
    metrics:
      - reports/seed_layout/metrics.json:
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
