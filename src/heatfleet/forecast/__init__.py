"""Heatmap forecasting (seed §4): windows and splits over runs, the seed's CNN and STGNN,
baselines, the seed's metrics, tables and figures, and a predict API on saved checkpoints."""
