"""heatfleet: human-aware fleet management of factory AMRs, as a reproducible pipeline."""

__version__ = "0.1.0"
