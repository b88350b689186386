# @package _global_
# The seed's scale (many layouts, 2 h runs, 100 workers); GPU and cluster for later stages.
profile_name: full
sim:
  worker_counts: [25, 50, 100]
  seeds: [0, 1, 2]
  duration_s: 7200
  trajectories: none
layout:
  seed:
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
