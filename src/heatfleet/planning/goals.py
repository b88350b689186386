"""Goal sets as initial node values for :func:`heatfleet.planning.fields.distance_field`."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from heatfleet.grid import GridSpec
from heatfleet.planning.fields import PlanningError

EXACT_RADIUS_CELLS = 3
"""Around a point goal in open, uniform-cost floor, nodes this close get their exact value;
the interpolation's error is largest near the goal, so this roughly halves the error."""


def point_goal(
    grid: GridSpec,
    cost: NDArray[np.float64],
    x: float,
    y: float,
    exact_radius: int = EXACT_RADIUS_CELLS,
) -> NDArray[np.float64]:
    """Initial node values ``[ny+1, nx+1]`` for a goal at world point ``(x, y)``.

    Raises:
        PlanningError: when the point lies off the grid or in an obstacle.
    """
    if not (grid.x0 <= x < grid.x1 and grid.y0 <= y < grid.y1):
        raise PlanningError(f"goal ({x:g}, {y:g}) is off the grid {grid.extent}")
    ci, cj = grid.cell_at(x, y)
    c0 = cost[cj, ci]
    if not math.isfinite(c0):
        raise PlanningError(f"goal ({x:g}, {y:g}) lies in an obstacle cell (i={ci}, j={cj})")
    r = exact_radius + 1
    block = cost[max(cj - r, 0) : cj + r + 1, max(ci - r, 0) : ci + r + 1]
    near = block.shape == (2 * r + 1, 2 * r + 1) and bool(np.all(block == c0))
    # the nodes that can be given a value: within r nodes of the goal's cell
    j0, i0 = max(cj - r, 0), max(ci - r, 0)
    jj = np.arange(j0, min(cj + r + 2, grid.ny + 1))[:, None]
    ii = np.arange(i0, min(ci + r + 2, grid.nx + 1))[None, :]
    d = np.hypot(grid.x0 + ii * grid.cell - x, grid.y0 + jj * grid.cell - y)
    goal = np.full((grid.ny + 1, grid.nx + 1), np.inf)
    window = goal[j0 : j0 + d.shape[0], i0 : i0 + d.shape[1]]
    if near:
        inside = d <= exact_radius * grid.cell
        window[inside] = d[inside] * c0
    else:  # only the corners of the goal's own cell
        for i, j in ((ci, cj), (ci + 1, cj), (ci, cj + 1), (ci + 1, cj + 1)):
            window[j - j0, i - i0] = d[j - j0, i - i0] * c0
    return goal


def cells_goal(
    grid: GridSpec, cost: NDArray[np.float64], cells: NDArray[np.integer]
) -> NDArray[np.float64]:
    """Initial node values for a goal made of whole cells (flat indices): 0 on their corners.

    Raises:
        PlanningError: when a cell is off the grid or every goal cell is an obstacle.
    """
    cells = np.asarray(cells, dtype=np.int64).reshape(-1)
    if cells.size == 0:
        raise PlanningError("the goal has no cell")
    if cells.min() < 0 or cells.max() >= grid.n_cells:
        raise PlanningError(f"goal cell outside 0..{grid.n_cells - 1}")
    i, j = grid.unflat(cells)
    free = np.isfinite(cost[j, i])
    if not free.any():
        raise PlanningError(f"every goal cell is an obstacle (first: i={i[0]}, j={j[0]})")
    goal = np.full((grid.ny + 1, grid.nx + 1), np.inf)
    i, j = i[free], j[free]
    for di in (0, 1):
        for dj in (0, 1):
            goal[j + dj, i + di] = 0.0
    return goal
