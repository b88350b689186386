# @package _global_
# CI: the whole DAG in minutes.
profile_name: tiny
layout:
  count: 2
sim:
  layouts: [seed, wfc_000]
  worker_counts: [30]
  duration_s: 240
  render_seconds: 30
detections:
  use: [zara1]
  max_seconds: 120
  render_seconds: 20
