"""Heatmap forecasting (seed §4): windows over runs, baselines, the seed's metrics."""
