"""Cost maps from average heatmaps (STAR §5.2, Figure 26) and fields to station groups (Fig. 27).

The average occupancy probability of each cell is discretised by thresholds into cost levels
(level 0 below the first threshold); each level has a traversal cost; obstacles, and cells too
close to them for the robot's body, cost ``inf``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from heatfleet.errors import InputError
from heatfleet.grid import GridSpec, dilate_by_disk
from heatfleet.planning.fields import PlanningError, distance_fields
from heatfleet.planning.goals import point_goal


def worker_cost(
    counts: NDArray[np.floating] | NDArray[np.integer], occupied_cost: float
) -> NDArray[np.float64]:
    """``[ny, nx]`` the cost workers add: ``occupied_cost`` per (expected) worker ``counts
    [ny, nx]`` in a cell, half of it in the eight cells around (none beyond the grid)."""
    c = np.asarray(counts)
    return worker_cost_at(c[None], np.zeros(c.shape, dtype=np.int64), occupied_cost)


def worker_cost_at(
    layers: NDArray[np.floating] | NDArray[np.integer],
    pick: NDArray[np.integer],
    occupied_cost: float,
) -> NDArray[np.float64]:
    """``[ny, nx]`` each cell's :func:`worker_cost` in the layer of ``layers [L, ny, nx]`` that
    ``pick [ny, nx]`` names for it, ``worker_cost(layers[pick[j, i]])[j, i]``, computed for
    that cell alone (a cell priced at the time the robot would reach it). The sums run in
    the order of ``scipy.ndimage.convolve`` with the ring's weights (the same bits).

    Raises:
        PlanningError: when ``pick``'s shape is not a layer's or names no layer.
    """
    if pick.shape != layers.shape[1:]:
        raise PlanningError(f"pick has shape {pick.shape}, a layer {layers.shape[1:]}")
    if pick.size and not (0 <= pick.min() and pick.max() < layers.shape[0]):
        raise PlanningError(f"pick names layers outside 0..{layers.shape[0] - 1}")
    out: NDArray[np.float64] = occupied_cost * _ring_at(layers, pick)
    return out


@numba.njit(cache=True)
def _ring_at(
    layers: NDArray[np.floating] | NDArray[np.integer], pick: NDArray[np.integer]
) -> NDArray[np.float64]:
    """``[ny, nx]`` each cell's count in its layer ``pick[j, i]`` plus half of each of the
    eight around it, summed row by row from the lower left as the convolution sums them."""
    _, ny, nx = layers.shape
    out = np.empty((ny, nx))
    for j in range(ny):
        for i in range(nx):
            k = pick[j, i]
            tmp = 0.0
            for jj in range(j - 1, j + 2):
                for ii in range(i - 1, i + 2):
                    w = 1.0 if jj == j and ii == i else 0.5
                    inside = 0 <= jj < ny and 0 <= ii < nx
                    tmp += (float(layers[k, jj, ii]) if inside else 0.0) * w
            out[j, i] = tmp
    return out


def cost_levels(occupancy: NDArray[np.floating], thresholds: Sequence[float]) -> NDArray[np.int64]:
    """Level of every cell ``[ny, nx]``: how many thresholds its occupancy reaches."""
    t = np.asarray(thresholds, dtype=np.float64)
    if t.ndim != 1 or t.size == 0 or np.any(np.diff(t) <= 0):
        raise PlanningError(f"costmap.thresholds must be increasing, got {list(thresholds)}")
    occ = np.asarray(occupancy, dtype=np.float64)
    if np.isnan(occ).any() or (occ < 0).any():
        raise PlanningError("occupancy must be >= 0 and not NaN")
    return np.searchsorted(t, occ, side="right").astype(np.int64)


def cost_map(
    grid: GridSpec,
    occupancy: NDArray[np.floating],
    obstacles: NDArray[np.bool_],
    thresholds: Sequence[float],
    level_costs: Sequence[float],
    robot_radius_m: float = 0.0,
) -> NDArray[np.float64]:
    """Traversal cost per cell ``[ny, nx]``: level costs, ``inf`` on (inflated) obstacles."""
    costs = np.asarray(level_costs, dtype=np.float64)
    if costs.size != len(thresholds) + 1:
        need = len(thresholds) + 1
        raise PlanningError(f"costmap.level_costs needs {need} values, got {costs.size}")
    if np.any(costs <= 0) or not np.all(np.isfinite(costs)):
        raise PlanningError(f"costmap.level_costs must be finite and > 0, got {list(level_costs)}")
    cost = costs[cost_levels(occupancy, thresholds)]
    blocked = np.asarray(obstacles, dtype=bool)
    if robot_radius_m > 0:
        blocked = dilate_by_disk(grid, blocked, robot_radius_m)
    cost[blocked] = np.inf
    return cost


def obstacle_cost(
    grid: GridSpec,
    obstacles: NDArray[np.bool_],
    robot_radius_m: float = 0.0,
    multipliers: NDArray[np.floating] | None = None,
) -> NDArray[np.float64]:
    """Traversal cost per cell ``[ny, nx]`` without workers: 1 (times ``multipliers``, per
    cell) on free cells, ``inf`` on obstacles grown by the robot's radius."""
    free = cost_map(grid, np.zeros(grid.shape), obstacles, [1.0], [1.0, 1.0], robot_radius_m)
    return free * (np.ones(grid.shape) if multipliers is None else multipliers)


def read_multipliers(path: str | Path, shape: tuple[int, int]) -> NDArray[np.float64]:
    """Per-cell cost multipliers ``[ny, nx]`` from a ``.npy`` file.

    Raises:
        InputError: naming the file when it is no readable ``.npy`` array of ``shape``.
    """
    try:
        values: NDArray[np.float64] = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise InputError(path, f"not a readable .npy cost grid: {exc}") from None
    if values.shape != shape:
        raise InputError(path, f"cost grid has shape {values.shape}, the layout's grid {shape}")
    return values


def group_goal(
    grid: GridSpec, cost: NDArray[np.float64], points: Sequence[tuple[float, float]]
) -> NDArray[np.float64]:
    """Initial node values for a goal made of several points (a station group's access points)."""
    if not points:
        raise PlanningError("a station group needs at least one access point")
    goal: NDArray[np.float64] = np.minimum.reduce([point_goal(grid, cost, x, y) for x, y in points])
    return goal


def group_fields(
    grid: GridSpec,
    cost: NDArray[np.float64],
    groups: Mapping[str, Sequence[tuple[float, float]]],
    threads: int = 1,
) -> NDArray[np.float64]:
    """Field D* fields to every group, ``[G, ny+1, nx+1]`` in the order of ``groups``, solved on
    up to ``threads`` threads."""
    problems = [(cost, group_goal(grid, cost, pts)) for pts in groups.values()]
    return np.stack(distance_fields(problems, grid.cell, threads=threads))


def station_groups(stations: Sequence[Mapping[str, Any]]) -> dict[str, list[tuple[float, float]]]:
    """Access points by group: ``station<k>`` for working stations of type k, ``coffee``."""
    groups: dict[str, list[tuple[float, float]]] = {}
    for s in stations:
        key = "coffee" if s["kind"] == "coffee" else f"station{int(s['station_type'])}"
        groups.setdefault(key, []).append((float(s["access"][0]), float(s["access"][1])))
    return dict(sorted(groups.items(), key=lambda kv: (kv[0] == "coffee", kv[0])))
