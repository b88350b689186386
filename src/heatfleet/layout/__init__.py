"""Factory layouts: Objects.xml I/O and rasterisation (WFC generation comes in issue 3)."""
