# @package _global_
# CI: the whole DAG in minutes.
profile_name: tiny
layout:
  count: 2
detections:
  use: [zara1]
  max_seconds: 120
  render_seconds: 20
