# The live loop, `heatfleet serve` (STAR §1.1, §2): camera detections in every second, the
# heatmap frame, the forecast, the cost map, fields and each robot's next command out.
layout: star_factory      # data/layouts/<layout> with its cost map (data/costmaps/<layout>) and average heatmap
forecaster: stgnn_transfer   # models/forecaster/<name>.pt; null: no forecast (the current heatmap only)
host: 127.0.0.1           # the address it binds to (loopback unless told otherwise)
port: 8765
token_env: HEATFLEET_TOKEN   # write endpoints need "Authorization: Bearer <the value of this variable>"
record_dir: null          # where the live frames are recorded (Parquet segments); null: not recorded
segment_s: 60             # seconds per recorded file
robots: 5                 # AMRs served, parked at the bays beside fleet.charger (fleet.robots: battery)
occupied_cost: 20.0       # cost added per expected worker in a cell (half of it next to one), as rl.baselines
horizon_s: 10             # the robots' replanning reads forecasts up to this far ahead, by arrival time
follower: replan_learned  # how robots move: agent (models/rl/policy.pt) | shortest | costmap | replan | replan_learned (rl.baselines (a)-(c), (e))
replan: recompute         # replanning robots every second: recompute (settled around the robot) | repair (from the second before)
threads: 2                # threads each second's distance fields (station groups, robots) are solved on
cameras:
  file: null              # a cameras file (name and field-of-view polygon each); null: tiles
  cols: 2
  rows: 2
  overlap_m: 2.0          # tiles overlap their neighbours by this much
assembly:
  merge_m: 0.5            # detections of two cameras closer than this are one person
  min_confidence: 0.3     # detections below are left out
  camera_timeout_s: 3.0   # a camera this far behind the newest is down for the second (its cells unobserved)
  max_ahead_s: 30.0       # detections further ahead of the open second are refused
  human_radius_m: 0.3
limits:
  batch_max: 5000         # detections per request
  queue_max: 256          # batches waiting to be assembled; beyond, the oldest is dropped (counted)
  body_max_bytes: 2000000
