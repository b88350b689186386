"""Fields on cell corners: the one bilinear sampler of the project.

A field (Field D* values, walking distances, direction components) lives on the ``ny+1 × nx+1``
corners of a :class:`~heatfleet.grid.GridSpec`; inside a cell it is the bilinear blend of the
cell's four corners. :func:`locate` finds the cell and the fractions of a point, :func:`blend`
and :func:`blend_gradient` give the value and its gradient.

Off the grid nothing is extrapolated: :func:`locate` clamps the cell to the grid and the
fractions to [0, 1], so a point off the grid takes the value (and gradient) at the nearest point
of the grid's border. (The samplers this module replaced extrapolated the border cell's blend
linearly; their values off the grid differ.)

The functions are numba-compiled for the simulation kernel; Python hot paths call their plain
form (``locate.py_func``, ``blend.py_func``: the same source, no dispatch cost), and the plain
blend also takes NumPy arrays. :func:`value_at` and :func:`value_and_gradient` are the scalar
forms for one world point, :func:`sample` and :func:`gradient` the array forms.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, TypeVar

import numba
import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from numba.core.dispatcher import Dispatcher

    from heatfleet.grid import GridSpec

F = TypeVar("F", float, NDArray[np.float64])
"""What :func:`blend` and :func:`blend_gradient` work on: floats or arrays alike."""
Points = NDArray[np.floating] | float
"""Coordinates of world points for the array forms: an array, or one point's float."""


@numba.njit(cache=True, inline="always")
def locate(
    x: float, y: float, x0: float, y0: float, cell: float, nx: int, ny: int
) -> tuple[int, int, float, float]:
    """Cell ``(i, j)`` of a grid of ``nx × ny`` cells holding the point, and the fractions
    ``(u, v)`` in [0, 1] inside it. Off the grid both are clamped (no extrapolation): the point
    takes the nearest point of the grid's border."""
    fx = (x - x0) / cell
    fy = (y - y0) / cell
    i = min(max(math.floor(fx), 0), nx - 1)
    j = min(max(math.floor(fy), 0), ny - 1)
    return i, j, min(max(fx - i, 0.0), 1.0), min(max(fy - j, 0.0), 1.0)


def _blend(g00: F, g10: F, g01: F, g11: F, u: F, v: F) -> F:
    """Bilinear blend of the corners ``g[j, i]``, ``g[j, i+1]``, ``g[j+1, i]``,
    ``g[j+1, i+1]`` at fractions ``(u, v)``, on floats or arrays alike."""
    return (1 - u) * (1 - v) * g00 + u * (1 - v) * g10 + (1 - u) * v * g01 + u * v * g11


blend: Dispatcher[Callable[[float, float, float, float, float, float], float]] = numba.njit(
    cache=True, inline="always"
)(_blend)
"""The compiled :func:`_blend`, typed on floats as compiled code calls it (numba's stubs type a
call of a compiled function through ``Callable[P, R]``, which loses the type variable);
``blend.py_func`` is ``_blend``."""


@numba.njit(cache=True)
def blend_gradient(g00: F, g10: F, g01: F, g11: F, u: F, v: F, cell: float) -> tuple[F, F]:
    """Gradient ``(d/dx, d/dy)`` per metre of the bilinear blend (arguments as :func:`blend`)."""
    gx = ((1 - v) * (g10 - g00) + v * (g11 - g01)) / cell
    gy = ((1 - u) * (g01 - g00) + u * (g11 - g10)) / cell
    return gx, gy


def corners(
    field: NDArray[np.float64], grid: GridSpec, x: Points, y: Points
) -> tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
]:
    """Array form of :func:`locate`: ``(g00, g10, g01, g11, u, v)`` of each point's cell."""
    fx = (np.asarray(x, dtype=np.float64) - grid.x0) / grid.cell
    fy = (np.asarray(y, dtype=np.float64) - grid.y0) / grid.cell
    i = np.clip(np.floor(fx).astype(np.int64), 0, grid.nx - 1)
    j = np.clip(np.floor(fy).astype(np.int64), 0, grid.ny - 1)
    u = np.clip(fx - i, 0.0, 1.0)
    v = np.clip(fy - j, 0.0, 1.0)
    return field[j, i], field[j, i + 1], field[j + 1, i], field[j + 1, i + 1], u, v


def sample(field: NDArray[np.float64], grid: GridSpec, x: Points, y: Points) -> NDArray[np.float64]:
    """Field values at world points, shape of ``x`` (``inf`` where a corner is unreachable)."""
    with np.errstate(invalid="ignore"):
        out = _blend(*corners(field, grid, x, y))
    return np.where(np.isnan(out), np.inf, out)


def gradient(
    field: NDArray[np.float64], grid: GridSpec, x: Points, y: Points
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gradient of the field at world points (field units per metre), each the shape of ``x``."""
    with np.errstate(invalid="ignore"):
        return blend_gradient.py_func(*corners(field, grid, x, y), grid.cell)


def value_at(
    field: NDArray[np.float64],
    grid: GridSpec,
    x: float,
    y: float,
    cell: tuple[int, int] | None = None,
) -> float:
    """Value at one point in scalar arithmetic (Python hot paths): the blend of the corners of
    its cell (:func:`locate`), or of ``cell`` (a cell whose closed square holds the point: the
    fractions are clamped to [0, 1] all the same). Finite exactly when the four corners are
    (NaN or inf otherwise, as the blend gives them, without NumPy's warnings)."""
    if cell is None:
        i, j, u, v = locate.py_func(x, y, grid.x0, grid.y0, grid.cell, grid.nx, grid.ny)
    else:
        i, j = cell
        u = min(max((x - grid.x0) / grid.cell - i, 0.0), 1.0)
        v = min(max((y - grid.y0) / grid.cell - j, 0.0), 1.0)
    g = (field[j, i], field[j, i + 1], field[j + 1, i], field[j + 1, i + 1])
    if math.isfinite(g[0]) and math.isfinite(g[1]) and math.isfinite(g[2]) and math.isfinite(g[3]):
        return float(_blend(*g, u, v))
    with np.errstate(invalid="ignore"):
        return float(_blend(*g, u, v))


def value_and_gradient(
    field: NDArray[np.float64], grid: GridSpec, x: float, y: float
) -> tuple[float, float, float]:
    """Value and gradient (per metre) at one point, in scalar arithmetic (Python hot paths)."""
    i, j, u, v = locate.py_func(x, y, grid.x0, grid.y0, grid.cell, grid.nx, grid.ny)
    g = (field[j, i], field[j, i + 1], field[j + 1, i], field[j + 1, i + 1])
    gx, gy = blend_gradient.py_func(*g, u, v, grid.cell)
    return float(_blend(*g, u, v)), float(gx), float(gy)
