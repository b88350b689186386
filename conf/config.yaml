# heatfleet's composed configuration. params.yaml is this composition (never hand-edit it);
# regenerate with `heatfleet config write-params` or let `dvc exp run -S ...` recompose it.
defaults:
  - _self_
  - layout: default
  - heatmap: default
  - detections: eth_ucy
  - workers: star
  - split: default
  - sim: default
  - costmap: default
  - forecast: default
  - rl: default
  - fleet: default
  - serve: default
  - tracking: default
  - profile: small

# The profile chosen below (tiny | small | full); each profile file sets it.
profile_name: small
# Seed of everything random in the pipeline.
seed: 0
paths:
  # third-party inputs carried in the repository (read-only; data/external/*/SOURCES.md)
  external: data/external
  data: data
  models: models
  reports: reports
