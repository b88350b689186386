profile_name: small
seed: 0
paths: {shared: ../shared, data: data, models: models, reports: reports}
layout:
  id: seed
  objects_xml: data/layouts/seed_factory_objects.xml
  cell_m: 1.0
  bounds: [-50.0, -50.0, 50.0, 50.0]
heatmap: {human_radius_m: 0.3, frame_rate_hz: 1.0}
detections:
  cell_m: 0.5
  max_gap_s: 2.0
  max_seconds: null
  render_seconds: 60
  scenes:
    eth: {file: data/trajectories/eth/obsmat.txt, format: eth-obsmat, frame_period_s: 0.0666666667}
    hotel: {file: data/trajectories/hotel/obsmat.txt, format: eth-obsmat, frame_period_s: 0.04}
    zara1: {file: data/trajectories/zara1/crowds_zara01.txt, format: eth-ucy, frame_period_s: 0.04}
    univ: {file: data/trajectories/univ/students003.txt, format: eth-ucy, frame_period_s: 0.04}
  use: [eth, hotel, zara1]
tracking: {uri: null, experiment: heatfleet}
