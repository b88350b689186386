# @package _global_
# The seed's scale (many layouts, 2 h runs, 100 workers); GPU and cluster for later stages.
profile_name: full
layout:
  cell_m: 0.5
detections:
  use: [eth, hotel, zara1, univ]
  render_seconds: 120
