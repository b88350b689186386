"""Robot kinematics on the grid: straight moves in sub-steps that never cut a wall corner.

A move of ``dist`` metres along a heading is cut into sub-steps of at most ``substep`` metres.
A sub-step is refused when the cell it ends in is blocked, or when it crosses a cell corner
diagonally (both the column and the row change) and either of the two side cells is blocked:
so a robot passes a wall's end only through free cells, never through the corner between two
blocked ones. A refused sub-step slides: the robot keeps the sub-step's larger axis component
alone, else the smaller one, else stays ("bumped" in every case). Sliding is what a robot does
along a wall, and the shortest paths of Field D* graze walls. A move stops at the first
sub-step within ``goal_radius`` of the goal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from heatfleet.grid import GridSpec
from heatfleet.lattice import blend, gradient, locate

N_HEADINGS = 36
"""Headings every 10 degrees; action ``N_HEADINGS`` is "stop"."""
STOP = N_HEADINGS
HEADING_STEP = 2 * math.pi / N_HEADINGS
UNIT = np.stack(
    [np.cos(np.arange(N_HEADINGS) * HEADING_STEP), np.sin(np.arange(N_HEADINGS) * HEADING_STEP)],
    axis=1,
)
"""Unit vectors ``[36, 2]`` of the headings (heading k points at ``k * 10`` degrees from +x)."""


def heading_index(dx: float, dy: float) -> int:
    """The heading (0..35) nearest the direction ``(dx, dy)``."""
    return round(math.atan2(dy, dx) / HEADING_STEP) % N_HEADINGS


@dataclass(frozen=True)
class Move:
    """Outcome of one move: the end point, whether a sub-step was refused, whether the goal
    was reached."""

    x: float
    y: float
    bumped: bool
    reached: bool


def free(grid: GridSpec, blocked: NDArray[np.bool_], i: int, j: int) -> bool:
    """Whether cell ``(i, j)`` exists and is not blocked."""
    return 0 <= i < grid.nx and 0 <= j < grid.ny and not blocked[j, i]


def _step_ok(
    grid: GridSpec, blocked: NDArray[np.bool_], x: float, y: float, nx_: float, ny_: float
) -> bool:
    """Whether the sub-step from ``(x, y)`` to ``(nx_, ny_)`` is allowed (see the module)."""
    i0, j0 = grid.cell_at(x, y)
    i1, j1 = grid.cell_at(nx_, ny_)
    if not free(grid, blocked, i1, j1):
        return False
    if i1 != i0 and j1 != j0:
        return free(grid, blocked, i1, j0) and free(grid, blocked, i0, j1)
    return True


class Stride(NamedTuple):
    """How far one move goes and where it stops early."""

    dist: float
    """Metres to travel (speed × step)."""
    substep: float
    """Longest sub-step, metres (at most half a cell keeps every crossing checked)."""
    goal: tuple[float, float]
    """The move stops at the first sub-step within ``goal_radius`` of the goal."""
    goal_radius: float


def move(
    grid: GridSpec, blocked: NDArray[np.bool_], x: float, y: float, heading: int, stride: Stride
) -> Move:
    """Move from ``(x, y)`` along ``heading`` (0..35) by ``stride.dist`` metres.

    Args:
        grid: the grid of ``blocked``.
        blocked: ``[ny, nx]`` cells the robot may not enter (outside the grid counts as blocked).
        x, y: start, world metres (in a free cell).
        heading: heading index.
        stride: the move's length, sub-step and goal.
    """
    dist, substep, goal, goal_radius = stride
    n = max(1, math.ceil(dist / substep - 1e-9))
    dx, dy = UNIT[heading, 0] * dist / n, UNIT[heading, 1] * dist / n
    bumped = False
    for _ in range(n):
        if _step_ok(grid, blocked, x, y, x + dx, y + dy):
            x, y = x + dx, y + dy
        else:
            bumped = True
            first, second = ((dx, 0.0), (0.0, dy)) if abs(dx) >= abs(dy) else ((0.0, dy), (dx, 0.0))
            for sx, sy in (first, second):
                if (sx or sy) and _step_ok(grid, blocked, x, y, x + sx, y + sy):
                    x, y = x + sx, y + sy
                    break
        if math.hypot(x - goal[0], y - goal[1]) <= goal_radius:
            return Move(x, y, bumped, True)
    return Move(x, y, bumped, False)


def close_pinches(
    blocked: NDArray[np.bool_], keep: NDArray[np.bool_] | None = None
) -> NDArray[np.bool_]:
    """``blocked`` with every diagonal pinch closed: where two blocked cells touch only at a
    corner, the gap between them has zero width, yet a distance field on cell corners passes
    through it. One of the two free cells of each such 2 × 2 block is blocked (the first one
    not in ``keep``), repeated until no pinch is left, so the fields the robot follows only use
    passages :func:`move` allows."""
    b = blocked.copy()
    keep = np.zeros_like(b) if keep is None else keep
    while True:
        a, c = b[:-1, :-1], b[1:, 1:]  # (j, i), (j+1, i+1)
        d, e = b[:-1, 1:], b[1:, :-1]  # (j, i+1), (j+1, i)
        changed = False
        for first, second, pinch in (
            ((0, 1), (1, 0), a & c & ~d & ~e),
            ((0, 0), (1, 1), d & e & ~a & ~c),
        ):
            for j, i in zip(*np.nonzero(pinch), strict=True):
                if b[j + first[0], i + first[1]] or b[j + second[0], i + second[1]]:
                    continue  # closed by an earlier fix in this pass
                dj, di = first if not keep[j + first[0], i + first[1]] else second
                b[j + dj, i + di] = True
                changed = True
        if not changed:
            return b


def best_heading(
    grid: GridSpec,
    blocked: NDArray[np.bool_],
    field: NDArray[np.float64],
    x: float,
    y: float,
    stride: Stride,
) -> int | None:
    """The heading whose straight 1-step move ends lowest on ``field`` (corner values
    ``[ny+1, nx+1]``), looking at all 36 at once; of the headings that pass the goal, the one
    passing closest wins. Each heading's move ends before its first sub-step that :func:`move`
    would refuse (no sliding in the look-ahead). When no heading ends lower than staying
    (pressed against a wall, where only sliding makes progress), the heading nearest the
    field's steepest descent; None where that is undefined too (at the goal, or no way on)."""
    dist, substep, goal, goal_radius = stride
    n = max(1, math.ceil(dist / substep - 1e-9))
    k = _look_ahead(blocked, field, x, y, cells_of(grid), (dist, n), (*goal, goal_radius), UNIT)
    if k >= 0:
        return int(k)
    gx, gy = gradient(field, grid, np.array(x), np.array(y))
    if np.isfinite(gx) and np.isfinite(gy) and math.hypot(gx, gy) > 1e-12:
        return heading_index(-float(gx), -float(gy))
    return None


def look_ahead_reach(dist: float) -> float:
    """Metres around the robot (a box: :func:`heatfleet.planning.fields.nodes_around`) within
    which :func:`best_heading` reads the field for moves of ``dist`` metres: ``dist``, and a
    hair more for the rounding of the sub-steps."""
    return dist + 1e-9 * max(1.0, dist)


Cells = tuple[float, float, float, int, int]
"""A grid as compiled code takes it: ``(x0, y0, cell, nx, ny)``."""


def cells_of(grid: GridSpec) -> Cells:
    """``grid`` as :data:`Cells`."""
    return grid.x0, grid.y0, grid.cell, grid.nx, grid.ny


@numba.njit(cache=True)
def _look_ahead(
    blocked: NDArray[np.bool_],
    field: NDArray[np.float64],
    x: float,
    y: float,
    cells: Cells,
    moves: tuple[float, int],
    goal: tuple[float, float, float],
    unit: NDArray[np.float64],
) -> int:
    """:func:`best_heading`'s look-ahead over the ``unit [H, 2]`` headings, each a move of
    ``moves = (dist, n)``: ``n`` sub-steps along ``dist`` metres from ``(x, y)`` on the grid
    ``cells``: the heading passing closest to the goal ``(x, y, radius)`` when one passes
    within its radius, else the one ending lowest on ``field`` when that is lower than
    staying; -1 when none is."""
    x0, y0, cell, _, _ = cells
    dist, n = moves
    goal_x, goal_y, goal_radius = goal
    step = dist / n
    i0, j0 = math.floor((x - x0) / cell), math.floor((y - y0) / cell)
    closest = np.full(unit.shape[0], np.inf)
    ends = np.empty(unit.shape[0])
    for h in range(unit.shape[0]):
        pi, pj, ex, ey = i0, j0, x, y
        for s in range(n):
            px = x + unit[h, 0] * ((s + 1) * step)
            py = y + unit[h, 1] * ((s + 1) * step)
            fi, fj = math.floor((px - x0) / cell), math.floor((py - y0) / cell)
            if _shut(blocked, fi, fj) or (
                fi != pi and fj != pj and (_shut(blocked, fi, pj) or _shut(blocked, pi, fj))
            ):
                break
            closest[h] = min(closest[h], math.hypot(px - goal_x, py - goal_y))
            pi, pj, ex, ey = fi, fj, px, py
        ends[h] = _sample(field, ex, ey, cells)
    if closest.min() <= goal_radius:
        return int(np.argmin(closest))
    k = int(np.argmin(ends))
    return k if ends[k] < _sample(field, x, y, cells) - 1e-9 else -1


@numba.njit(cache=True, inline="always")
def _shut(blocked: NDArray[np.bool_], i: int, j: int) -> bool:
    """Whether cell ``(i, j)`` is blocked or off the grid."""
    return not (0 <= i < blocked.shape[1] and 0 <= j < blocked.shape[0]) or blocked[j, i]


@numba.njit(cache=True, inline="always")
def _sample(field: NDArray[np.float64], x: float, y: float, cells: Cells) -> float:
    """:func:`heatfleet.lattice.sample` at one point, compiled."""
    x0, y0, cell, nx, ny = cells
    i, j, u, v = locate(x, y, x0, y0, cell, nx, ny)
    out = blend(field[j, i], field[j, i + 1], field[j + 1, i], field[j + 1, i + 1], u, v)
    return np.inf if math.isnan(out) else out
