"""Crowd simulation of factory workers: world, ORCA, behaviour, recorders (core writes no files)."""
