"""Cameras of the live loop: named fields of view on the factory floor and the cells they see.

A camera's field of view is a polygon in world metres (the floor area its video analytics
localise people in, STAR §2). A cell is seen by a camera when its centre lies inside the
polygon; cells no live camera sees are *unobserved* in that second's frame.

A cameras file (YAML) lists them::

    cameras:
      - name: cam_north
        fov: [[-20, 0], [20, 0], [20, 15], [-20, 15]]

Without a file, :func:`tile_cameras` covers the grid with ``cols × rows`` overlapping
rectangles (every cell seen, the overlaps by two or four cameras).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from matplotlib.path import Path as PolygonPath
from numpy.typing import NDArray

from heatfleet.errors import InputError
from heatfleet.grid import GridSpec


@dataclass(frozen=True)
class Camera:
    """One camera: its name and field of view ``fov`` ``[K >= 3, 2]`` (metres)."""

    name: str
    fov: tuple[tuple[float, float], ...]

    def sees(self, x: NDArray[np.floating], y: NDArray[np.floating]) -> NDArray[np.bool_]:
        """``[N]`` whether each point ``(x, y)`` (arrays ``[N]``) lies in the field of view
        (its boundary included)."""
        pts = np.column_stack((np.asarray(x, float).ravel(), np.asarray(y, float).ravel()))
        # a small radius grows a polygon of one orientation and shrinks the other: testing
        # both includes the boundary whichever way the file lists the points
        poly = np.asarray(self.fov)
        inside: NDArray[np.bool_] = PolygonPath(poly).contains_points(
            pts, radius=1e-9
        ) | PolygonPath(poly[::-1]).contains_points(pts, radius=1e-9)
        return inside

    def to_dict(self) -> dict[str, Any]:
        """JSON form: ``{"name", "fov": [[x, y], …]}``."""
        return {"name": self.name, "fov": [list(p) for p in self.fov]}


def coverage(grid: GridSpec, cameras: Sequence[Camera]) -> NDArray[np.bool_]:
    """``[C, ny, nx]`` the cells each camera sees (by cell centre)."""
    xs, ys = grid.cell_centers()
    return np.stack([c.sees(xs, ys).reshape(grid.shape) for c in cameras])


def tile_cameras(grid: GridSpec, cols: int, rows: int, overlap_m: float) -> list[Camera]:
    """``cols × rows`` rectangular cameras tiling the grid's extent, each grown by
    ``overlap_m / 2`` into its neighbours (so neighbouring cameras share ``overlap_m``),
    named ``cam_<col>_<row>`` from the bottom-left."""
    x0, x1, y0, y1 = grid.extent
    xs = np.linspace(x0, x1, cols + 1)
    ys = np.linspace(y0, y1, rows + 1)
    h = overlap_m / 2
    out = []
    for r in range(rows):
        for c in range(cols):
            a, b = max(xs[c] - h, x0), min(xs[c + 1] + h, x1)
            d, e = max(ys[r] - h, y0), min(ys[r + 1] + h, y1)
            box = ((a, d), (b, d), (b, e), (a, e))
            out.append(Camera(f"cam_{c}_{r}", tuple((float(p), float(q)) for p, q in box)))
    return out


def read_cameras(path: str | Path) -> list[Camera]:
    """The cameras of a cameras file (see the module docstring).

    Raises:
        InputError: naming the file and the camera's index when the file is not YAML, a camera
            lacks a name or its polygon has fewer than three finite points, or two share a name.
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise InputError(path, f"not a readable cameras file: {exc}") from None
    items = data.get("cameras") if isinstance(data, dict) else None
    if not isinstance(items, list) or not items:
        raise InputError(path, "expected a mapping with a non-empty list 'cameras'")
    cams = [_camera(path, k, item) for k, item in enumerate(items)]
    names = [c.name for c in cams]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(path, f"camera names must be unique, repeated: {', '.join(dup)}")
    return cams


def _camera(path: Path, k: int, item: Any) -> Camera:
    where = f"cameras[{k}]"
    if not isinstance(item, dict) or not isinstance(item.get("name"), str) or not item["name"]:
        raise InputError(path, "expected {name: <text>, fov: [[x, y], ...]}", where)
    try:
        fov = np.asarray(item.get("fov"), dtype=float)
    except (TypeError, ValueError):
        fov = np.zeros((0, 2))
    if fov.ndim != 2 or fov.shape[0] < 3 or fov.shape[1] != 2 or not np.isfinite(fov).all():
        raise InputError(path, "fov must be a polygon of at least 3 finite [x, y] points", where)
    return Camera(item["name"], tuple((float(x), float(y)) for x, y in fov))


def write_cameras(path: str | Path, cameras: Sequence[Camera]) -> None:
    """Write a cameras file :func:`read_cameras` reads."""
    from heatfleet.io import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text(yaml.safe_dump({"cameras": [c.to_dict() for c in cameras]}))
