"""The compiled core of the distance fields: the padded lattice, Field D*'s triangle update,
Dijkstra-8's edge update and a binary heap.

A cost grid ``[ny, nx]`` and its corner nodes ``[ny+1, nx+1]`` are held *padded and flat*, in
arrays of the same layout: the nodes with a border of one node all round (``(ny+3)·(nx+3)``,
row width ``w = nx+3``), each cell at the index of its lower-left corner node, obstacles
elsewhere. Every neighbour of a real node and every cell around it then exists at a fixed flat
step (:func:`offsets`), so the updates need no bounds checks nor divisions; border nodes are
marked done (never settled) and hold ``inf``.

Neighbour ``k`` of a node is counter-clockwise from east (even ``k`` straight, odd diagonal);
triangle ``t`` lies between neighbours ``t`` and ``t+1``. See :mod:`heatfleet.planning.fields`
for the update's definition and its properties.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

SQRT2 = math.sqrt(2.0)
NBR_DI = np.array([1, 1, 0, -1, -1, -1, 0, 1], dtype=np.int64)
NBR_DJ = np.array([0, 1, 1, 1, 0, -1, -1, -1], dtype=np.int64)
# Per triangle t: its straight and diagonal neighbours, its cell and the other cell along the
# straight edge (0 lower-left, 1 lower-right, 2 upper-left, 3 upper-right of the node).
TRI_STRAIGHT = np.array([0, 2, 2, 4, 4, 6, 6, 0], dtype=np.int64)
TRI_DIAGONAL = np.array([1, 1, 3, 3, 5, 5, 7, 7], dtype=np.int64)
TRI_CELL = np.array([3, 3, 2, 2, 0, 0, 1, 1], dtype=np.int64)
TRI_OTHER = np.array([1, 2, 3, 0, 2, 1, 0, 3], dtype=np.int64)
FOCUS_SLOPE = 0.7
"""The focus heuristic's slope in units of the least cell cost: below ``1/√2``, so that every
node's value exceeds that of each neighbour it depends on by more than the heuristic's change
between them (at least ``c/√2`` for a straight neighbour, ``c`` for a diagonal one, ``c`` the
cheapest cell) and nodes settled in key order come after everything they depend on."""
# Per neighbour k: the two cells beside the edge to it (the same one twice for a diagonal).
EDGE_A = np.array([1, 3, 2, 2, 0, 0, 0, 1], dtype=np.int64)
EDGE_B = np.array([3, 3, 3, 2, 2, 0, 1, 1], dtype=np.int64)


def pad_cost(cost: NDArray[np.float64]) -> NDArray[np.float64]:
    """``[(ny+3)·(nx+3)]`` the cells ``[ny, nx]`` laid out as the padded nodes, each at its
    lower-left corner node, with obstacles all round; flat."""
    ny, nx = cost.shape
    out = np.full((ny + 3, nx + 3), np.inf)
    out[1 : ny + 1, 1 : nx + 1] = cost
    return out.ravel()


def pad_nodes(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """``[(ny+3)·(nx+3)]`` node values ``[ny+1, nx+1]`` with a border of ``inf``, flat."""
    nny, nnx = np.shape(values)
    out = np.full((nny + 2, nnx + 2), np.inf)
    out[1:-1, 1:-1] = values
    return out.ravel()


def pad_mask(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """``[(ny+3)·(nx+3)]`` a node mask ``[ny+1, nx+1]`` with a border of False, flat."""
    nny, nnx = np.shape(mask)
    out = np.zeros((nny + 2, nnx + 2), dtype=np.bool_)
    out[1:-1, 1:-1] = mask
    return out.ravel()


def border(nny: int, nnx: int) -> NDArray[np.bool_]:
    """``[(ny+3)·(nx+3)]`` True on the border nodes of ``nny × nnx`` real nodes."""
    b = np.ones((nny + 2, nnx + 2), dtype=np.bool_)
    b[1:-1, 1:-1] = False
    return b.ravel()


def unpad_nodes(flat: NDArray[np.float64], nny: int, nnx: int) -> NDArray[np.float64]:
    """``[nny, nnx]`` the real nodes of a padded flat node array (a copy)."""
    return flat.reshape(nny + 2, nnx + 2)[1:-1, 1:-1].copy()


@numba.njit(cache=True)
def offsets(w: int) -> NDArray[np.int64]:
    """``[12]`` flat steps in arrays of row width ``w``: to the 8 neighbours of a node, then to
    its 4 cells (lower-left, lower-right, upper-left, upper-right)."""
    off = np.empty(12, dtype=np.int64)
    for k in range(8):
        off[k] = NBR_DI[k] + NBR_DJ[k] * w
    off[8:] = np.array([-w - 1, -w, -1, 0])
    return off


@numba.njit(cache=True, inline="always")
def touches_free(cost: NDArray[np.float64], p: int, off: NDArray[np.int64]) -> bool:
    """Whether padded node ``p`` is a corner of a free (finite-cost) cell."""
    for c in range(8, 12):
        if cost[p + off[c]] < np.inf:
            return True
    return False


@numba.njit(cache=True, inline="always")
def interp_cost(g1: float, g2: float, c: float, b: float) -> float:
    """The least cost from s through one triangle, in cell units: the minimum over every path
    Ferguson & Stentz's ComputeCost considers, taken together rather than by their case split.

    ``g1``: value at the straight neighbour s1, ``g2``: at the diagonal neighbour s2 (``inf``:
    unknown), ``c``: cost of the cell holding s, s1, s2, ``b``: cost of the other cell along
    edge s–s1.
    """
    v = min(c, b) + g1  # along the edge s–s1, on its cheaper side
    f = g1 - g2
    if c == np.inf or not f > 0.0:  # s2 no lower than s1 (or unknown): nothing beats the edge
        return v
    v = min(v, c * SQRT2 + g2)  # the diagonal to s2
    if 2.0 * f * f < c * c:  # to the optimal point of the edge s1–s2
        v = min(v, g1 + math.sqrt(c * c - f * f))
    if 2.0 * b * b < c * c:  # along s–s1 on the cheap side, then across to s2
        v = min(v, g2 + b + math.sqrt(c * c - b * b))
    return v


@numba.njit(cache=True, inline="always")
def triangle(
    g: NDArray[np.float64], cost: NDArray[np.float64], p: int, t: int, off: NDArray[np.int64]
) -> float:
    """Padded node ``p``'s value through its triangle ``t`` from its neighbours' values ``g``
    on the cells ``cost`` (both padded and flat); ``off``: :func:`offsets`."""
    c = cost[p + off[8 + TRI_CELL[t]]]
    b = cost[p + off[8 + TRI_OTHER[t]]]
    return interp_cost(g[p + off[TRI_STRAIGHT[t]]], g[p + off[TRI_DIAGONAL[t]]], c, b)


@numba.njit(cache=True, inline="always")
def best_triangle(
    g: NDArray[np.float64], cost: NDArray[np.float64], p: int, off: NDArray[np.int64]
) -> tuple[float, int]:
    """Padded node ``p``'s Field D* value over its 8 triangles and the triangle giving it
    (-1: none finite)."""
    best, tri = np.inf, -1
    for t in range(8):
        v = triangle(g, cost, p, t, off)
        if v < best:
            best, tri = v, t
    return best, tri


@numba.njit(cache=True, inline="always")
def best_through(
    g: NDArray[np.float64], cost: NDArray[np.float64], p: int, k: int, off: NDArray[np.int64]
) -> tuple[float, int]:
    """Padded node ``p``'s best value through the two triangles that hold its neighbour ``k``,
    and which of them gives it."""
    t = (k + 7) % 8
    v = triangle(g, cost, p, t, off)
    v2 = triangle(g, cost, p, k, off)
    return (v2, k) if v2 < v else (v, t)


@numba.njit(cache=True, inline="always")
def edge_value(
    g: NDArray[np.float64], cost: NDArray[np.float64], p: int, k: int, off: NDArray[np.int64]
) -> float:
    """Padded node ``p``'s Dijkstra-8 value through the edge to its neighbour ``k``: a straight
    edge costs the cheaper of its two cells, a diagonal ``√2`` times its cell's cost."""
    c = min(cost[p + off[8 + EDGE_A[k]]], cost[p + off[8 + EDGE_B[k]]])
    return float(g[p + off[k]] + (SQRT2 * c if k % 2 == 1 else c))


@numba.njit(cache=True, inline="always")
def heuristic(p: int, focus: NDArray[np.float64], w: int) -> float:
    """The focus heuristic at padded node ``p``: ``slope`` × its distance in cells to the
    point ``(col, row)`` of ``focus = [col, row, slope, …]`` (0 when the slope is 0)."""
    if focus[2] == 0.0:
        return 0.0
    row = p // w
    dx = p - row * w - focus[0]
    dy = row - focus[1]
    return float(focus[2] * math.sqrt(dx * dx + dy * dy))


@numba.njit(cache=True)
def focus_on(cost: NDArray[np.float64], watch: NDArray[np.bool_], w: int) -> NDArray[np.float64]:
    """``[col, row, slope]``: the centre of the ``watch`` nodes and ``FOCUS_SLOPE`` × the least
    cell cost (slope 0 without watched nodes or free cells)."""
    col = row = 0.0
    n = 0
    least = np.inf
    for p in range(watch.size):
        least = min(least, cost[p])
        if watch[p]:
            r = p // w
            col += p - r * w
            row += r
            n += 1
    if n == 0 or least == np.inf:
        return np.zeros(3)
    return np.array([col / n, row / n, FOCUS_SLOPE * least])


@numba.njit(cache=True, inline="always")
def heap_push(
    keys: NDArray[np.float64], vals: NDArray[np.int64], size: int, key: float, val: int
) -> int:
    """Push ``(key, val)`` on the binary min-heap of ``size`` entries; the new size."""
    k = size
    while k > 0:  # move the hole up past every parent above the key
        parent = (k - 1) >> 1
        if keys[parent] <= key:
            break
        keys[k] = keys[parent]
        vals[k] = vals[parent]
        k = parent
    keys[k] = key
    vals[k] = val
    return size + 1


@numba.njit(cache=True, inline="always")
def heap_pop(
    keys: NDArray[np.float64], vals: NDArray[np.int64], size: int
) -> tuple[float, int, int]:
    """Pop the least entry of the heap: its key, its value and the new size."""
    key = keys[0]
    val = vals[0]
    size -= 1
    last, last_val = keys[size], vals[size]
    k = 0
    while True:  # move the hole down past every child below the last entry
        child = 2 * k + 1
        if child >= size:
            break
        if child + 1 < size and keys[child + 1] < keys[child]:
            child += 1
        if last <= keys[child]:
            break
        keys[k] = keys[child]
        vals[k] = vals[child]
        k = child
    keys[k] = last
    vals[k] = last_val
    return key, val, size
