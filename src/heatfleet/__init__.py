"""heatfleet: human-aware fleet management of factory AMRs, as a reproducible pipeline."""

from heatfleet.cache import sync_numba_caches

__version__ = "0.1.0"

sync_numba_caches()
