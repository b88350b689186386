"""Where the robots charge and park: the charger and one bay per robot beside it.

STAR's factory has no charger, so ``fleet.charger: auto`` places one: on a free cell
beside an obstacle (a wall spot rather than the middle of an aisle), the one with the least
summed obstacle-only distance to the working stations' access points. Every robot has its own
bay, a free cell near the charger (nearest first along the obstacle-only field); a robot parked
at its bay charges there. Robots start at their bays and return to them when idle.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from heatfleet.errors import InputError
from heatfleet.lattice import sample
from heatfleet.rl.scenario import PlanningLayout, Point


def _access_cells(layout: PlanningLayout) -> NDArray[np.bool_]:
    g = layout.grid
    mask = np.zeros(g.shape, dtype=bool)
    for x, y in layout.access.values():
        i, j = g.cell_at(x, y)
        mask[j, i] = True
    return mask


def _centre_distances(layout: PlanningLayout, goal: Point) -> NDArray[np.float64]:
    """Obstacle-only metres from every cell centre to ``goal``, ``[ny, nx]`` (``inf`` where
    blocked or unreachable)."""
    xs, ys = layout.grid.cell_centers()
    d = sample(layout.field(goal), layout.grid, xs, ys)
    return np.where(layout.blocked, np.inf, d)


def auto_charger(layout: PlanningLayout) -> Point:
    """The charger's position for ``fleet.charger: auto`` (see the module docstring): a cell
    centre.

    Raises:
        InputError: naming the layout when no free cell beside an obstacle reaches a station.
    """
    blocked = layout.blocked
    padded = np.pad(blocked, 1, constant_values=True)
    beside = padded[:-2, 1:-1] | padded[2:, 1:-1] | padded[1:-1, :-2] | padded[1:-1, 2:]
    candidates = ~blocked & beside & ~_access_cells(layout)
    total = sum(_centre_distances(layout, p) for p in layout.access.values())
    total = np.where(candidates, total, np.inf)
    if not np.isfinite(total).any():
        raise InputError(f"layout {layout.key}", "no free cell beside a wall reaches a station")
    j, i = np.unravel_index(int(np.argmin(total)), total.shape)  # first minimum: row-major
    xs, ys = layout.grid.cell_centers()
    return float(xs[j, i]), float(ys[j, i])


def bays(layout: PlanningLayout, charger: Point, count: int) -> list[Point]:
    """``count`` bay positions (cell centres): the free cells nearest the charger along the
    obstacle-only field, the charger's own cell first; access-point cells are left to the
    stations.

    Raises:
        InputError: naming the fleet when fewer than ``count`` such cells reach the charger.
    """
    d = _centre_distances(layout, charger)
    d = np.where(_access_cells(layout), np.inf, d)
    order = np.argsort(d, axis=None, kind="stable")[:count]
    if len(order) < count or not np.isfinite(d.ravel()[order]).all():
        free = int(np.isfinite(d).sum())
        raise InputError(
            "fleet.robots.count",
            f"{count} robots, but only {free} free cells reach the charger at {charger}",
        )
    xs, ys = layout.grid.cell_centers()
    return [(float(xs.ravel()[k]), float(ys.ravel()[k])) for k in order]
