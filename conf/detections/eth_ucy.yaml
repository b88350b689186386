# Real pedestrian tracks (ETH/BIWI, UCY) turned into 1 Hz heatmaps: the detections -> heatmap
# entry point. frame_period_s = seconds per frame number; see data/external/trajectories/SOURCES.md.
cell_m: 0.5
max_gap_s: 2.0
# Cut each scene to its first max_seconds seconds (null: whole recording).
max_seconds: null
render_seconds: 60
scenes:
  eth:
    file: trajectories/eth/obsmat.txt
    format: eth-obsmat
    frame_period_s: 0.0666666667   # 6 frames = 0.4 s
  hotel:
    file: trajectories/hotel/obsmat.txt
    format: eth-obsmat
    frame_period_s: 0.04           # 10 frames = 0.4 s (25 fps)
  zara1:
    file: trajectories/zara1/crowds_zara01.txt
    format: eth-ucy
    frame_period_s: 0.04
  univ:
    file: trajectories/univ/students003.txt
    format: eth-ucy
    frame_period_s: 0.04
# Scenes this profile converts (keys of scenes).
use: [eth, hotel, zara1]
