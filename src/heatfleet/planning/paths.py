"""Reading distance fields: values anywhere, direction fields, and any-angle paths.

A field lives on cell corners; inside a cell it is the bilinear interpolation of the cell's four
corner values, so it has a gradient everywhere a cell is free. Paths descend that interpolated
field in small steps (any angle, no staircase), never entering an obstacle cell, and stop at the
goal; a start that cannot reach the goal is refused instead of looping.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from heatfleet.grid import GridSpec
from heatfleet.lattice import gradient, value_and_gradient, value_at
from heatfleet.planning.fields import PlanningError


def direction_field(field: NDArray[np.float64], grid: GridSpec) -> NDArray[np.float64]:
    """Unit direction of steepest descent at every cell centre, ``[ny, nx, 2]`` (0 where
    undefined: obstacles, unreachable cells, flat goal cells)."""
    xs, ys = grid.cell_centers()
    gx, gy = gradient(field, grid, xs, ys)
    norm = np.hypot(gx, gy)
    ok = np.isfinite(norm) & (norm > 1e-12)
    out = np.zeros((*grid.shape, 2))
    out[ok, 0] = -gx[ok] / norm[ok]
    out[ok, 1] = -gy[ok] / norm[ok]
    return out


@dataclass(frozen=True)
class Path:
    """A path: world points ``[K, 2]`` from start to goal, its length (m) and cost (cost·m)."""

    points: NDArray[np.float64]
    length: float
    cost: float


def _touching_cells(grid: GridSpec, x: float, y: float) -> list[tuple[int, int]]:
    """Cells whose closed square holds the point (1, 2 or 4 of them), on the grid."""
    # the unclamped cell coordinates: neither GridSpec.cell_at (one cell) nor lattice.locate
    # (clamped to the grid) tells which cells a point on or near a cell line touches
    fx = (x - grid.x0) / grid.cell
    fy = (y - grid.y0) / grid.cell
    eps = 1e-9
    cols = {math.floor(fx)} | ({round(fx) - 1, round(fx)} if abs(fx - round(fx)) < eps else set())
    rows = {math.floor(fy)} | ({round(fy) - 1, round(fy)} if abs(fy - round(fy)) < eps else set())
    return [(i, j) for i in cols for j in rows if 0 <= i < grid.nx and 0 <= j < grid.ny]


def point_cost(cost: NDArray[np.float64], grid: GridSpec, x: float, y: float) -> float:
    """Cost at a world point: its cell's, or on a cell edge or corner the cheapest cell that
    touches it (a path may run along an obstacle's boundary); inf off the grid."""
    return min((float(cost[j, i]) for i, j in _touching_cells(grid, x, y)), default=math.inf)


def path_metrics(
    points: NDArray[np.float64], cost: NDArray[np.float64], grid: GridSpec
) -> tuple[float, float]:
    """Length and cost (segment length × cost at its midpoint) of a polyline ``[K, 2]``."""
    seg = np.diff(points, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    mid = (points[1:] + points[:-1]) / 2
    costs = np.array([point_cost(cost, grid, float(x), float(y)) for x, y in mid])
    return float(lengths.sum()), float((lengths * costs).sum()) if len(costs) else 0.0


def free_value(
    field: NDArray[np.float64], cost: NDArray[np.float64], grid: GridSpec, x: float, y: float
) -> float:
    """Field value at a point as seen from the free cells that touch it (inf if none)."""
    best = math.inf
    for i, j in _touching_cells(grid, x, y):
        if not math.isfinite(cost[j, i]):
            continue
        g = value_at(field, grid, x, y, (i, j))
        if g < best:
            best = g
    return best


def _segment_free(
    cost: NDArray[np.float64], grid: GridSpec, a: tuple[float, float], b: tuple[float, float]
) -> bool:
    """Whether a short segment (under a cell long) keeps out of obstacle interiors."""
    for t in (0.25, 0.5, 0.75, 1.0):
        x = a[0] + t * (b[0] - a[0])
        y = a[1] + t * (b[1] - a[1])
        if not math.isfinite(point_cost(cost, grid, x, y)):
            return False
    return True


HEADINGS = np.stack(
    [
        np.cos(np.linspace(0, 2 * np.pi, 32, endpoint=False)),
        np.sin(np.linspace(0, 2 * np.pi, 32, endpoint=False)),
    ],
    axis=1,
)


GOAL_SNAP_CELLS = 1.5
"""A path that stalls this close (in cells) to a point goal ends with a straight segment to it."""
STEP_SCALES = (1.0, 0.5, 0.25, 0.1)
"""Fractions of the step tried, longest first, until one lowers the value."""


def extract_path(
    field: NDArray[np.float64],
    cost: NDArray[np.float64],
    grid: GridSpec,
    start: tuple[float, float],
    step: float = 0.2,
    goal_tolerance: float = 1e-6,
    goals: Sequence[tuple[float, float]] = (),
) -> Path:
    """Descend the field from ``start`` to the goal, any angle, never into an obstacle.

    Each step goes ``step`` cells along the steepest descent of the interpolated field (the
    gradient, or the best of 32 headings where the gradient is undefined or blocked), shorter
    when needed, and must lower the value.

    Args:
        field: node values ``[ny+1, nx+1]``.
        cost: the cell costs it was computed on ``[ny, nx]``.
        grid: the grid.
        start: world point.
        step: step length in cells.
        goal_tolerance: stop when the field value falls below this (cost·m).
        goals: the goal points of point goals; the path ends with a straight segment to the
            nearest once descent reaches its cell, where the field is flat.

    Raises:
        PlanningError: the start is off the grid, in an obstacle, or cannot reach the goal, or
            descent stalls (a bounded number of steps).
    """
    x, y = float(start[0]), float(start[1])
    value = _start_value(field, cost, grid, x, y)
    h = step * grid.cell
    points = [(x, y)]
    max_steps = int(4 * (value / grid.cell / step + grid.nx + grid.ny)) + 100
    for _ in range(max_steps):
        if value <= goal_tolerance:
            break
        moved = _descend(field, cost, grid, (value, x, y), h)
        if moved is None:
            if any(math.hypot(x - p[0], y - p[1]) <= GOAL_SNAP_CELLS * grid.cell for p in goals):
                break
            raise PlanningError(f"path descent stalled at ({x:g}, {y:g}) with value {value:g}")
        value, x, y = moved
        points.append((x, y))
    else:
        raise PlanningError(f"path from {start} did not reach the goal in {max_steps} steps")
    pts = np.asarray(_snap_to_goal(points, goals, grid))
    length, path_cost = path_metrics(pts, cost, grid)
    return Path(pts, length, path_cost)


def _start_value(
    field: NDArray[np.float64], cost: NDArray[np.float64], grid: GridSpec, x: float, y: float
) -> float:
    """The field value at a valid start; raises :class:`PlanningError` otherwise."""
    if not (grid.x0 <= x < grid.x1 and grid.y0 <= y < grid.y1):
        raise PlanningError(f"start ({x:g}, {y:g}) is off the grid {grid.extent}")
    if not math.isfinite(point_cost(cost, grid, x, y)):
        raise PlanningError(f"start ({x:g}, {y:g}) lies in an obstacle cell")
    value = free_value(field, cost, grid, x, y)
    if not math.isfinite(value):
        raise PlanningError(f"goal is unreachable from ({x:g}, {y:g})")
    return value


def _descend(
    field: NDArray[np.float64],
    cost: NDArray[np.float64],
    grid: GridSpec,
    here: tuple[float, float, float],
    h: float,
) -> tuple[float, float, float] | None:
    """One step of length ``h`` (or a fraction) from ``here = (value, x, y)`` that lowers the
    value without crossing an obstacle: along the gradient if that works, else the best of the
    32 headings; None when no step does."""
    value, x, y = here
    with np.errstate(invalid="ignore"):  # NaN at an unreachable corner: headings are tried
        _, gx, gy = value_and_gradient(field, grid, x, y)
    norm = math.hypot(gx, gy)
    dirs = list(HEADINGS)
    if math.isfinite(norm) and norm > 1e-12:
        dirs.insert(0, np.array([-gx / norm, -gy / norm]))
    for scale in STEP_SCALES:
        best = (value, x, y)
        for d in dirs:
            nx_, ny_ = x + h * scale * d[0], y + h * scale * d[1]
            nv = free_value(field, cost, grid, nx_, ny_)
            if nv < best[0] - 1e-12 and _segment_free(cost, grid, (x, y), (nx_, ny_)):
                best = (nv, nx_, ny_)
                if d is dirs[0] and len(dirs) > len(HEADINGS):
                    break  # the gradient step works: take it
        if best[0] < value:
            return best
    return None


def _snap_to_goal(
    points: list[tuple[float, float]], goals: Sequence[tuple[float, float]], grid: GridSpec
) -> list[tuple[float, float]]:
    """The points, ending at the nearest point goal when the last one is close to it."""
    if not goals:
        return points
    x, y = points[-1]
    end = min(goals, key=lambda p: math.hypot(x - p[0], y - p[1]))
    if math.hypot(x - end[0], y - end[1]) <= GOAL_SNAP_CELLS * grid.cell and points[-1] != tuple(
        end
    ):
        return [*points, (float(end[0]), float(end[1]))]
    return points
