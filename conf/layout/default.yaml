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

# WFC samples (heatfleet.layout.samples) used in turn, one per generated layout; for the tiled
# model they name the tileset's subsets (the same three kinds of factory).
samples: [hall, bays, cells]
# Accepted layouts the `layouts` stage makes.
count: 8
# overlapping: WFC on the samples (mxgmn's first model); tiled: the simple tiled model on the
# factory tileset (heatfleet.layout.factory_tiles), see docs/layouts.md for the comparison.
model: tiled

# Structure every layout is measured on (reports/layouts/stats.md) and tiled layouts must have.
min_aisle_m: 2.0     # stations on aisles at least this wide that lead to the gate
door_max_m: 2.5      # the widest door of a room
min_room_m2: 16.0    # the smallest walled area that is a room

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

tiled:
  tileset: factory       # data/samples/<tileset>.xml, written by the samples stage
  tiles_x: 16            # 6 m tiles: a 96 m square factory
  tiles_y: 16
  gate_tiles: 1
  main_aisles: true      # plain floor from the gate to the bottom wall and across the middle
  station_rows: [hall]   # subsets with rows of stations fixed along both sides of the cross aisle
  heuristic: entropy
  max_attempts: 400

constraints:
  stations_per_type: [2, 3]
  coffee_machines: [1, 4]
  min_free_share: 0.6
  worker_radius_m: 0.3
