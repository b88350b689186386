# Factory layouts: STAR's own factory and WFC-generated ones (workflow steps 1-4).
defaults:
  - palette: factory
  - _self_

# The STAR factory (STAR D5.8 §3.2, Figure 10): a 100 m square of walls in a 120 m world.
star_factory:
  id: star_factory
  objects_xml: layouts/seed_factory_objects.xml   # relative to paths.external
  cell_m: 1.0
  # Heatmap area (xmin, ymin, xmax, ymax): the 100 m square of the outer walls. Pinned because
  # one inner wall of the STAR file pokes 0.34 m through the top wall.
  bounds: [-50.0, -50.0, 50.0, 50.0]

# WFC samples (heatfleet.layout.samples) used in turn, one per generated layout.
samples: [hall, bays, cells]
# Accepted layouts the `layouts` stage makes.
count: 8

generator:
  width_cells: 100
  height_cells: 100
  cell_m: 1.0
  tile_cells: 2          # WFC works on tiles of tile_cells x tile_cells cells
  n: 3
  symmetry: 8
  heuristic: entropy     # entropy | mrv | scanline
  gate_tiles: 5          # the gate opening in the top wall, in tiles (10 m at the defaults)
  max_station_cells: 6   # longer station blocks are cut into stations
  max_attempts: 200      # seeds tried per accepted layout

constraints:
  stations_per_type: [2, 3]
  coffee_machines: [1, 4]
  min_free_share: 0.6
  worker_radius_m: 0.3
