"""Heatmap forecasting (STAR §4): windows and splits over runs, STAR's CNN and STGNN,
baselines, STAR's metrics, tables and figures, and a predict API on saved checkpoints."""
