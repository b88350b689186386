"""The simulated world of a layout: wall segments, navigation fields, targets, queues, the gate.

Everything here is computed once per layout: the obstacle boxes as line segments (cut to at
most 2 m and hashed), a navigation grid over the whole world (STAR's gate stands outside its
walls, so workers walk around the outside to the 10 m gap), the access point and queue slots of
every station and coffee machine, one Field D* field and descent-direction field per target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from heatfleet.errors import LayoutFormatError
from heatfleet.grid import GridSpec, dilate_by_disk
from heatfleet.lattice import locate, value_at
from heatfleet.layout.access import access_points
from heatfleet.layout.objects_xml import FactoryLayout, SceneObject
from heatfleet.layout.raster import obstacle_mask
from heatfleet.planning.fields import distance_fields
from heatfleet.planning.goals import point_goal
from heatfleet.sim.kernel import DirectionFields, WallHash, obstacle_reach

SEGMENT_MAX_M = 2.0
HASH_CELL_M = 2.0
WALL_HORIZON_S = 2.0
"""The longest ORCA obstacle horizon (``sim.time_horizon_obst``) a world's wall hash serves."""
WALL_SPEED_MPS = 2.0
"""The fastest preferred walking speed (a profile's ``speed.max``) a world's wall hash serves."""
GUARD_CELL_M = 1.0
GUARD_REACH_M = 1.0
"""Segments this close to a cell of the guard's hash are hashed in it: at least the largest
body radius a profile may have (``workers.radius_m <= 1``), so every clearance below a body's
radius is exact on it, as on the full hash, from far fewer segments a cell."""
ORCA_CELL_M = 1.0
"""Cells of a run's ORCA wall hash (:class:`heatfleet.sim.obstacles.TemporaryObstacles`)."""
ORCA_SLACK_M = 0.01
"""Grows a run's ORCA reach when hashing: no wall within it is lost to rounding."""
QUEUE_SPACING_M = 0.8
QUEUE_SLOTS = 8


@dataclass(frozen=True)
class Target:
    """A place workers go to: a working station or a coffee machine."""

    name: str
    kind: str
    station_type: int
    access: tuple[float, float]
    slots: tuple[tuple[float, float], ...]
    """Queue slots in front of the access point, nearest first."""


@dataclass
class World:
    """Static data of a simulation (see the module docstring)."""

    layout: FactoryLayout
    nav: GridSpec
    targets: list[Target]
    fields: NDArray[np.float64]
    """``[T, ny+1, nx+1]`` Field D* values to each target's access point (m)."""
    directions: DirectionFields
    """Unit descent directions ``[T, ny+1, nx+1, 2]`` on the navigation grid's corners."""
    walls: WallHash
    """The obstacle boxes' edges as segments, hashed within :attr:`wall_reach` (ORCA's)."""
    guard: WallHash
    """The same segments hashed within :data:`GUARD_REACH_M` on 1-m cells: the wall guard's,
    the spawn's and the checks' clearances against a body's radius."""
    gate: SceneObject
    radius: float
    wall_reach: float
    """Every segment this close (m) to a hash cell is hashed in it: the kernel's
    :func:`~heatfleet.sim.kernel.obstacle_reach` of a run must not exceed it."""

    def of_type(self, station_type: int) -> list[int]:
        """Indices of the targets that are stations of a type."""
        return [
            k
            for k, t in enumerate(self.targets)
            if t.kind == "station" and t.station_type == station_type
        ]

    @property
    def coffees(self) -> list[int]:
        """Indices of the coffee machines."""
        return [k for k, t in enumerate(self.targets) if t.kind == "coffee"]

    def path_distance(self, target: int, x: float, y: float) -> float:
        """Walking distance (m) from (x, y) to a target's access point: bilinear on its field,
        or, next to walls where a corner is unreachable, the best nearby node plus the straight
        distance to it."""
        f = self.fields[target]
        g = self.nav
        d = value_at(f, g, x, y)
        if math.isfinite(d):
            return d
        i, j, _, _ = locate.py_func(x, y, g.x0, g.y0, g.cell, g.nx, g.ny)
        j0, j1 = max(j - 2, 0), min(j + 4, g.ny + 1)
        i0, i1 = max(i - 2, 0), min(i + 4, g.nx + 1)
        jj, ii = np.mgrid[j0:j1, i0:i1]
        d = np.hypot(g.x0 + ii * g.cell - x, g.y0 + jj * g.cell - y)
        return float(np.min(f[j0:j1, i0:i1] + d))


def box_segments(corners: NDArray[np.float64]) -> list[tuple[float, float, float, float]]:
    """A box's edges (corners ``[4, 2]`` in order) as segments ``(ax, ay, bx, by)`` of at most
    :data:`SEGMENT_MAX_M`."""
    out = []
    for a, b in zip(corners, np.roll(corners, -1, axis=0), strict=True):
        k = max(1, math.ceil(float(np.hypot(*(b - a))) / SEGMENT_MAX_M))
        for s in range(k):
            p = a + (b - a) * s / k
            q = a + (b - a) * (s + 1) / k
            out.append((float(p[0]), float(p[1]), float(q[0]), float(q[1])))
    return out


def _segments(layout: FactoryLayout) -> NDArray[np.float64]:
    out = [seg for o in layout.objects if o.is_obstacle for seg in box_segments(o.corners())]
    return np.asarray(out, dtype=np.float64).reshape(-1, 4)


def hash_segments(
    seg: NDArray[np.float64], grid: GridSpec, reach: float
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """CSR of the segments ``[S, 4]`` whose bounding box, grown by ``reach``, touches each cell
    of ``grid``: offsets ``[n_cells + 1]`` and segment indices, cell after cell (each cell's in
    segment order)."""
    seg = np.asarray(seg, dtype=np.float64).reshape(-1, 4)
    c = grid.cell
    i0 = np.maximum(np.floor((np.minimum(seg[:, 0], seg[:, 2]) - reach - grid.x0) / c), 0)
    j0 = np.maximum(np.floor((np.minimum(seg[:, 1], seg[:, 3]) - reach - grid.y0) / c), 0)
    i1 = np.minimum(np.floor((np.maximum(seg[:, 0], seg[:, 2]) + reach - grid.x0) / c), grid.nx - 1)
    j1 = np.minimum(np.floor((np.maximum(seg[:, 1], seg[:, 3]) + reach - grid.y0) / c), grid.ny - 1)
    ni = np.maximum(i1 - i0 + 1, 0).astype(np.int64)
    nj = np.maximum(j1 - j0 + 1, 0).astype(np.int64)
    counts = ni * nj
    of = np.repeat(np.arange(len(seg)), counts)  # each segment's cells, segment after segment
    k = np.arange(of.size) - np.repeat(np.cumsum(counts) - counts, counts)
    cells = (j0[of].astype(np.int64) + k // ni[of]) * grid.nx + i0[of].astype(np.int64) + k % ni[of]
    start = np.zeros(grid.n_cells + 1, dtype=np.int64)
    start[1:] = np.cumsum(np.bincount(cells, minlength=grid.n_cells))
    return start, of[np.argsort(cells, kind="stable")].astype(np.int64)


def queue_slots(
    nav: GridSpec,
    cost: NDArray[np.float64],
    centre: tuple[float, float],
    access: tuple[float, float],
    count: int = QUEUE_SLOTS,
) -> tuple[tuple[float, float], ...]:
    """FIFO queue slots in front of an access point, nearest first: straight out from the
    object, turning aside (left, then right) where the straight way is blocked, every slot on
    walkable floor and no closer than 0.7 spacing to earlier slots."""
    n = np.array([access[0] - centre[0], access[1] - centre[1]])
    n = n / max(float(np.hypot(*n)), 1e-9)
    heads = [n, np.array([-n[1], n[0]]), np.array([n[1], -n[0]])]
    placed = [np.array(access, dtype=np.float64)]
    for _ in range(count):
        for d in heads:
            p = placed[-1] + QUEUE_SPACING_M * d
            i, j = nav.cell_at(p[0], p[1])
            if not (nav.contains(i, j) and np.isfinite(cost[j, i])):
                continue
            if min(float(np.hypot(*(p - q))) for q in placed) < 0.7 * QUEUE_SPACING_M:
                continue
            placed.append(p)
            break
        else:
            break
    return tuple((float(p[0]), float(p[1])) for p in placed[1:])


def descent_directions(field: NDArray[np.float64], cell: float) -> NDArray[np.float64]:
    """Unit descent direction at every node ``[ny+1, nx+1, 2]``: the mean of the bilinear
    gradients of the free cells around it (cells with an unreachable corner are skipped)."""
    g00, g10, g01, g11 = field[:-1, :-1], field[:-1, 1:], field[1:, :-1], field[1:, 1:]
    ok = np.isfinite(g00) & np.isfinite(g10) & np.isfinite(g01) & np.isfinite(g11)
    # lattice.blend_gradient at u = v = 0.5 is this in another order of operations (other bits)
    with np.errstate(invalid="ignore"):
        gx = np.where(ok, (g10 + g11 - g00 - g01) / (2 * cell), 0.0)
        gy = np.where(ok, (g01 + g11 - g00 - g10) / (2 * cell), 0.0)
    sx = np.zeros(field.shape)
    sy = np.zeros(field.shape)
    for dj in (0, 1):
        for di in (0, 1):
            sx[dj : dj + gx.shape[0], di : di + gx.shape[1]] += gx
            sy[dj : dj + gy.shape[0], di : di + gy.shape[1]] += gy
    norm = np.hypot(sx, sy)
    out = np.zeros((*field.shape, 2))
    nz = norm > 1e-12
    out[nz, 0] = -sx[nz] / norm[nz]
    out[nz, 1] = -sy[nz] / norm[nz]
    # nodes without a free cell around (inside the inflated zone a crowd may push a worker
    # into): point to the neighbour with the least value + step, so nobody is left without way
    value = np.where(np.isfinite(field), field, np.inf)
    best = np.full(field.shape, np.inf)
    bdx = np.zeros(field.shape)
    bdy = np.zeros(field.shape)
    padded = np.pad(value, 1, constant_values=np.inf)
    ny, nx = field.shape
    for dj in (-1, 0, 1):
        for di in (-1, 0, 1):
            if di == dj == 0:
                continue
            cand = padded[1 + dj : 1 + dj + ny, 1 + di : 1 + di + nx] + cell * math.hypot(di, dj)
            better = cand < best
            best = np.where(better, cand, best)
            bdx = np.where(better, di / math.hypot(di, dj), bdx)
            bdy = np.where(better, dj / math.hypot(di, dj), bdy)
    fill = ~nz & np.isfinite(best) & (best < value + cell * 1.5)
    out[fill, 0] = bdx[fill]
    out[fill, 1] = bdy[fill]
    return out


def build_world(
    layout: FactoryLayout,
    radius: float = 0.3,
    nav_cell: float = 0.5,
    margin: float = 2.0,
    threads: int = 1,
) -> World:
    """Compile a layout into a :class:`World` (the targets' fields solved on up to ``threads``
    threads: the same world on any number).

    Raises:
        LayoutFormatError: naming the layout when it has no gate, or a station or coffee
            machine no worker can reach.
    """
    gates = layout.by_kind("gate")
    if not gates:
        raise LayoutFormatError(
            layout.layout_id, "layout has no gate: workers have nowhere to enter"
        )
    pts = np.concatenate([o.corners() for o in layout.objects])
    lo = pts.min(axis=0) - margin
    hi = pts.max(axis=0) + margin
    nav = GridSpec.covering(float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]), nav_cell)
    blocked = dilate_by_disk(nav, obstacle_mask(layout, nav), radius)
    cost = np.where(blocked, np.inf, 1.0)
    access = access_points(layout, nav, radius)
    targets, goals = [], []
    for o in layout.objects:
        if o.kind not in ("station", "coffee"):
            continue
        ax, ay = access[o.label]
        slots = queue_slots(nav, cost, (o.pos[0], o.pos[1]), (ax, ay))
        targets.append(Target(o.label, o.kind, o.station_type, (ax, ay), slots))
        goals.append((cost, point_goal(nav, cost, ax, ay)))
    f = np.stack(distance_fields(goals, nav.cell, threads=threads))
    dirs = np.stack([descent_directions(x, nav.cell) for x in f])
    seg = _segments(layout)
    # the farthest wall a worker may heed, plus a hash cell of margin
    reach = obstacle_reach.py_func(WALL_HORIZON_S, WALL_SPEED_MPS, radius) + HASH_CELL_M
    walls = wall_hash(seg, GridSpec.covering(nav.x0, nav.y0, nav.x1, nav.y1, HASH_CELL_M), reach)
    guard_grid = GridSpec.covering(nav.x0, nav.y0, nav.x1, nav.y1, GUARD_CELL_M)
    guard = wall_hash(seg, guard_grid, GUARD_REACH_M)
    directions = DirectionFields(dirs, nav.x0, nav.y0, nav.cell)
    return World(layout, nav, targets, f, directions, walls, guard, gates[0], radius, reach)


def orca_hash(world: World, reach: float) -> WallHash:
    """The world's segments hashed for a run whose agents heed walls up to ``reach`` (m, at
    most :attr:`World.wall_reach`, grown by :data:`ORCA_SLACK_M` by the caller): a 1-m cell
    lists every segment within it of any of its points, in segment order, so ORCA's obstacle
    lines (the segments within the reach, in that order) are those the world's full hash
    gives, from a fraction of the segments."""
    nav = world.nav
    grid = GridSpec.covering(nav.x0, nav.y0, nav.x1, nav.y1, ORCA_CELL_M)
    return wall_hash(world.walls.seg, grid, reach)


def hash_grid(walls: WallHash) -> GridSpec:
    """The cells a wall hash lists its segments on."""
    return GridSpec(walls.x0, walls.y0, walls.cell, walls.nx, walls.ny)


def wall_hash(seg: NDArray[np.float64], grid: GridSpec, reach: float) -> WallHash:
    """Segments ``[S, 4]`` hashed on ``grid``'s cells within ``reach`` (:func:`hash_segments`)."""
    start, idx = hash_segments(seg, grid, reach)
    return WallHash(seg, start, idx, grid.x0, grid.y0, grid.cell, grid.nx, grid.ny)
