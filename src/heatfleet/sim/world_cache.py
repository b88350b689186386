"""Built worlds kept on disk, keyed by what they are built from, so that a command-line run
starts simulating without solving the targets' fields again.

A world (:func:`heatfleet.sim.world.build_world`) depends on the layout, the workers' radius
and the navigation grid, and on the code that builds it: the key is a SHA-256 over the pickled
layout and parameters and over heatfleet's own source files, so an edit to any of them misses
the cache instead of loading a stale world. Entries are written atomically; one that cannot be
read back as a world of that key is rebuilt and replaced. The cache lives in
``worlds/`` of :func:`heatfleet.cache.cache_root`.
"""

from __future__ import annotations

import hashlib
import pickle
from pathlib import Path

from heatfleet.cache import cache_root, code_fingerprint
from heatfleet.io import atomic_path
from heatfleet.layout.objects_xml import FactoryLayout
from heatfleet.sim.world import World, build_world


def world_key(layout: FactoryLayout, radius: float, nav_cell: float, margin: float) -> str:
    """The cache key of the world built from these inputs by this code."""
    h = hashlib.sha256(code_fingerprint().encode())
    h.update(pickle.dumps((layout, radius, nav_cell, margin), protocol=5))
    return h.hexdigest()


def cached_world(
    layout: FactoryLayout,
    radius: float = 0.3,
    nav_cell: float = 0.5,
    margin: float = 2.0,
    threads: int = 1,
    folder: Path | None = None,
) -> World:
    """The world of :func:`~heatfleet.sim.world.build_world` for these inputs: read from the
    cache ``folder`` (default ``worlds/`` of the user's cache) when it holds it, else built
    and stored."""
    folder = cache_root() / "worlds" if folder is None else folder
    key = world_key(layout, radius, nav_cell, margin)
    path = folder / f"{key}.pkl"
    world = _read(path, key)
    if world is None:
        world = build_world(layout, radius, nav_cell, margin, threads)
        _write(path, key, world)
    return world


def _read(path: Path, key: str) -> World | None:
    """The cached world at ``path`` when it is one stored under ``key``; else None."""
    try:
        with path.open("rb") as f:
            stored_key, world = pickle.load(f)
    except (OSError, pickle.UnpicklingError, EOFError, ValueError, TypeError, AttributeError):
        return None
    return world if stored_key == key and isinstance(world, World) else None


def _write(path: Path, key: str, world: World) -> None:
    """Store ``world`` under ``key`` (atomically; a cache that cannot be written is skipped)."""
    try:
        with atomic_path(path) as tmp, tmp.open("wb") as f:
            pickle.dump((key, world), f, protocol=5)
    except OSError:
        return
