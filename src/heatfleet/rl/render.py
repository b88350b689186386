"""A picture of the path-following environment as an RGB array (Gymnasium's ``rgb_array``
render): obstacles, workers, the farthest forecast layer, the robot's trail, robot and goal."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from heatfleet.grid import GridSpec

FREE, BLOCKED, TEMPORARY = (245, 245, 245), (60, 60, 60), (140, 90, 40)
WORKER, FORECAST = (220, 40, 40), (150, 180, 235)
TRAIL, ROBOT, GOAL = (90, 90, 200), (20, 20, 160), (30, 160, 60)


def rgb_frame(
    grid: GridSpec,
    blocked: NDArray[np.bool_],
    counts: NDArray[np.integer],
    belief: NDArray[np.floating] | None,
    trail: Sequence[tuple[float, float]],
    goal: tuple[float, float],
    scale: int = 4,
    temporary: NDArray[np.bool_] | None = None,
) -> NDArray[np.uint8]:
    """``[ny * scale, nx * scale, 3]`` uint8, north up: free cells light, ``blocked [ny, nx]``
    dark, the cells of standing temporary objects (``temporary [ny, nx]``) brown, cells with a
    forecast belief of at least 0.1 (``belief [ny, nx]``) blue, cells with
    workers (``counts [ny, nx]``) red, the trail's cells (metres) and the robot (its last point)
    dark blue, the goal's cell green."""
    img = np.empty((*grid.shape, 3), dtype=np.uint8)
    img[:] = FREE
    img[blocked] = BLOCKED
    if temporary is not None:
        img[temporary] = TEMPORARY
    if belief is not None:
        img[(belief >= 0.1) & ~blocked] = FORECAST
    img[counts > 0] = WORKER
    for x, y in trail[:-1]:
        _paint(img, grid, x, y, TRAIL)
    _paint(img, grid, *goal, GOAL)
    if trail:
        _paint(img, grid, *trail[-1], ROBOT)
    return np.repeat(np.repeat(img[::-1], scale, axis=0), scale, axis=1)


def _paint(img: NDArray[np.uint8], grid: GridSpec, x: float, y: float, rgb: tuple) -> None:
    i, j = grid.cell_at(x, y)
    if 0 <= i < grid.nx and 0 <= j < grid.ny:
        img[j, i] = rgb
