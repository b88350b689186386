# The Hydra app for multirun sweeps: `python -m heatfleet.sweep -m stage=detections
# heatmap.human_radius_m=0.25,0.3`. It composes the same config.yaml as DVC, runs one stage's
# task per job (joblib launcher locally) and writes each job's outputs into its own Hydra
# output folder. Clusters: add `hydra/launcher=submitit_slurm` or `hydra/launcher=ray`
# (pip install -e '.[cluster]'), see README.
defaults:
  - config
  - _self_
  - override hydra/launcher: joblib

# The stage whose task each job runs (one of heatfleet.tasks.STAGES).
stage: detections

hydra:
  job:
    chdir: false
  launcher:
    n_jobs: 2
