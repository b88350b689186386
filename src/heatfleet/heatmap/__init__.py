"""Heatmaps: frames, the seed's raw log, the Parquet dataset format, averaging, detections."""
