"""Heatmaps: frames, STAR's raw log, the Parquet dataset format, averaging, detections."""
