"""Temporary obstacles on the STAR factory: where they may stand, the wall hash and detour disks
the kernel steps with, workers walking around them, what a run records, the GIF showing them."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
import shapely
import yaml
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import NDArray
from PIL import Image
from pydantic import ValidationError
from scipy.spatial import cKDTree

from heatfleet.grid import GridSpec, box_cells, box_corners
from heatfleet.heatmap.parquet import TEMPORARY_FILE, HeatmapFile
from heatfleet.heatmap.temporary import TemporaryObjects
from heatfleet.layout.objects_xml import read_objects_xml
from heatfleet.sim import kernel, obstacles, render
from heatfleet.sim.obstacles import (
    DETOUR_MARGIN_M,
    PlacedObstacle,
    TemporaryObstacles,
    candidate_spots,
)
from heatfleet.sim.params import SimParams, TemporaryObstacleParams
from heatfleet.sim.profiles import WorkerProfiles, parse_profiles
from heatfleet.sim.recorders import Recorders
from heatfleet.sim.run import Recording, RunSpec, recorded_objects, simulate_run
from heatfleet.sim.simulation import WALKING, RunStats, Simulation
from heatfleet.sim.world import (
    GUARD_REACH_M,
    World,
    box_segments,
    build_world,
    hash_segments,
    orca_hash,
)
from heatfleet.viz import HEATMAP_FIGSIZE, draw_heatmap
from tests.conftest import EXTERNAL, REPO

STAR_XML = EXTERNAL / "layouts/seed_factory_objects.xml"
PROFILES = yaml.safe_load((REPO / "conf/workers/star.yaml").read_text())
MANY = TemporaryObstacleParams(rate_per_h=120.0, dwell_s=[60, 240])
"""Several obstacles in a few simulated minutes (and some leave again)."""
NONE = TemporaryObstacleParams(rate_per_h=0.0)


def _params(p: TemporaryObstacleParams) -> SimParams:
    return SimParams(temporary_obstacles=p)


@pytest.fixture(scope="module")
def star_world() -> World:
    return build_world(read_objects_xml(STAR_XML, layout_id="star_factory"))


@pytest.fixture(scope="module")
def profiles() -> WorkerProfiles:
    return parse_profiles(PROFILES)


# --- geometry oracles (brute force, independent of the wall hash) ------------------------------
def _segment_distances(pts: NDArray[np.float64], seg: NDArray[np.float64]) -> NDArray[np.float64]:
    """Exact distance of every point ``[M, 2]`` to the nearest of the segments ``[S, 4]``."""
    a, ab = seg[:, :2], seg[:, 2:] - seg[:, :2]
    den = np.maximum((ab**2).sum(axis=1), 1e-300)
    out = np.empty(len(pts))
    for k in range(0, len(pts), 2000):
        p = pts[k : k + 2000, None, :]
        t = np.clip(((p - a) * ab).sum(axis=2) / den, 0.0, 1.0)
        out[k : k + 2000] = np.hypot(*(p - a - t[..., None] * ab).transpose(2, 0, 1)).min(axis=1)
    return out


def _box_gap(o: PlacedObstacle, pts: NDArray[np.float64]) -> NDArray[np.float64]:
    """Signed distance of points ``[M, 2]`` to an obstacle's box (negative inside) ``[M]``."""
    a = math.radians(o.yaw_deg)
    dx, dy = pts[:, 0] - o.x, pts[:, 1] - o.y
    ex = np.abs(math.cos(a) * dx + math.sin(a) * dy) - o.length / 2
    ey = np.abs(-math.sin(a) * dx + math.cos(a) * dy) - o.width / 2
    outside = np.hypot(np.maximum(ex, 0), np.maximum(ey, 0))
    return np.where((ex < 0) & (ey < 0), np.maximum(ex, ey), outside)


def _nearest(pts: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance of every point ``[M, 2]`` to the nearest of ``q`` ``[Q, 2]``."""
    return cKDTree(q).query(pts)[0]


def _wall_box(world: World) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    corners = np.concatenate([o.corners() for o in world.layout.objects if o.kind == "wall"])
    return corners.min(axis=0), corners.max(axis=0)


# --- candidate spots ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def centres(star_world: World) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The navigation cell centres ``[M, 2]`` in grid order and their exact distance to the
    edges of the layout's obstacles (shapely, not the wall hash) ``[M]``."""
    xs, ys = star_world.nav.cell_centers()
    pts = np.stack([xs.ravel(), ys.ravel()], axis=1)
    objects = [o for o in star_world.layout.objects if o.is_obstacle]  # walls and stations
    edges = shapely.GeometryCollection([shapely.Polygon(o.corners()).boundary for o in objects])
    return pts, shapely.distance(shapely.points(pts), edges)


@pytest.mark.parametrize(
    "p",
    [
        TemporaryObstacleParams(),
        TemporaryObstacleParams(
            size_m=[2.0, 1.0], passage_m=1.5, aisle_band_m=1.0, keep_clear_m=2.0
        ),
    ],
    ids=["defaults", "large"],
)
def test_candidate_spots_keep_their_distances(
    star_world: World,
    centres: tuple[NDArray[np.float64], NDArray[np.float64]],
    p: TemporaryObstacleParams,
) -> None:
    w = star_world
    spots = candidate_spots(w, p)
    half = 0.5 * math.hypot(*p.size_m)
    need = half + p.passage_m
    assert spots.shape[1] == 2 and len(spots) > 500
    clear = kernel.clearances(spots, w.walls)
    assert clear.min() >= need and clear.max() <= need + p.aisle_band_m
    access = np.array([t.access for t in w.targets])
    slots = np.array([q for t in w.targets for q in t.slots])
    assert _nearest(spots, access).min() >= half + p.keep_clear_m
    assert _nearest(spots, slots).min() >= half + w.radius + DETOUR_MARGIN_M
    gate = w.gate
    gate_room = 0.5 * math.hypot(gate.scale[0], gate.scale[1]) + half + p.keep_clear_m
    assert _nearest(spots, np.array([gate.pos[:2]])).min() >= gate_room
    lo, hi = _wall_box(w)
    assert np.all(spots >= lo + half) and np.all(spots <= hi - half)
    # nothing left out: the navigation cell centres meeting all of it (the distances to the
    # walls and stations exact) are the spots, in grid order
    pts, exact = centres
    ok = np.all((pts >= lo + half) & (pts <= hi - half), axis=1)
    ok &= (exact >= need) & (exact <= need + p.aisle_band_m)
    ok &= _nearest(pts, access) >= half + p.keep_clear_m
    ok &= _nearest(pts, slots) >= half + w.radius + DETOUR_MARGIN_M
    ok &= _nearest(pts, np.array([gate.pos[:2]])) >= gate_room
    expected = pts[ok]
    reachable = [np.isfinite(w.path_distance(0, x, y)) for x, y in expected]
    assert np.array_equal(spots, expected[reachable])


def test_no_rate_no_spots_and_no_obstacle(
    star_world: World, monkeypatch: pytest.MonkeyPatch
) -> None:
    def refuse(world: World, p: TemporaryObstacleParams) -> NDArray[np.float64]:
        raise AssertionError("candidate spots computed for a rate of 0")

    monkeypatch.setattr(obstacles, "candidate_spots", refuse)
    ob = TemporaryObstacles(star_world, NONE, 3, 3.0)
    assert ob.spots.shape == (0, 2)
    pos, active = np.zeros((1, 2)), np.ones(1, dtype=np.bool_)
    assert not any(ob.update(t, pos, active) for t in range(7200))
    assert ob.walls is ob.base and ob.detours.shape == (0, 3)
    assert ob.placed(7200) == [] and ob.dropped == 0


# --- determinism ------------------------------------------------------------------------------
def test_obstacles_come_from_a_generator_of_their_own(
    star_world: World, profiles: WorkerProfiles
) -> None:
    def placed(seed: int) -> list[PlacedObstacle]:
        sim = Simulation(star_world, profiles, 40, seed, _params(MANY))
        sim.run(300, Recorders())
        return sim.obstacles.placed(300)

    first = placed(5)
    assert len(first) >= 3
    assert placed(5) == first  # names, positions, yaw and seconds
    assert placed(6) != first
    # the workers' draws (profiles, speeds, arrivals, what is left of their generator) do not
    # depend on the obstacles
    sims = [
        Simulation(star_world, profiles, 60, 5, _params(TemporaryObstacleParams(rate_per_h=r)))
        for r in (0.0, 24.0, 120.0)
    ]
    for s in sims[1:]:
        assert np.array_equal(s.kind, sims[0].kind)
        assert np.array_equal(s.speed, sims[0].speed)
        assert np.array_equal(s.arrival, sims[0].arrival)
        assert s.rng.bit_generator.state == sims[0].rng.bit_generator.state


# --- the merged wall hash -----------------------------------------------------------------------
def _check_merged_hash(ob: TemporaryObstacles, world: World, rng: np.random.Generator) -> None:
    """The merged hash: the static segments in their order after the obstacles' in every cell,
    and clearances = min(static, exact distance to the boxes) within the hash's reach."""
    base, merged = ob.base, ob.walls
    n = len(base.seg)
    boxes = np.array([s for o in ob.standing for s in box_segments(o.corners())])
    assert np.array_equal(merged.seg[:n], base.seg) and np.array_equal(merged.seg[n:], boxes)
    cell_of = np.repeat(np.arange(base.nx * base.ny), np.diff(merged.start))
    static = merged.idx < n
    assert np.array_equal(merged.idx[static], base.idx)
    assert np.array_equal(
        cell_of[static], np.repeat(np.arange(base.nx * base.ny), np.diff(base.start))
    )
    same_cell = cell_of[1:] == cell_of[:-1]
    assert np.all(static[1:][same_cell] >= static[:-1][same_cell])  # the obstacles' come first
    centres = np.array([(o.x, o.y) for o in ob.standing])
    near = centres[rng.integers(len(centres), size=3000)] + rng.uniform(-9, 9, (3000, 2))
    lo, hi = _wall_box(world)
    pts = np.concatenate([near, rng.uniform(lo, hi, (1000, 2))])
    x1, y1 = base.x0 + base.nx * base.cell, base.y0 + base.ny * base.cell
    pts = pts[(pts[:, 0] > base.x0) & (pts[:, 0] < x1) & (pts[:, 1] > base.y0) & (pts[:, 1] < y1)]
    got = kernel.clearances(pts, merged)
    alone = kernel.clearances(pts, base)
    box = _segment_distances(pts, boxes)
    expected = np.minimum(alone, box)
    within = box <= ob.reach
    assert within.sum() > 1500
    np.testing.assert_allclose(got[within], expected[within], rtol=0, atol=1e-9)
    assert np.all(got >= expected - 1e-9) and np.all(got <= alone)
    _check_guard(kernel.clearances(pts, ob.guard), got)


def _check_guard(guard: NDArray[np.float64], full: NDArray[np.float64]) -> None:
    """The guard's clearances equal the full hash's, bit for bit, below its reach (and stay
    at or above it elsewhere)."""
    close = full < GUARD_REACH_M
    assert close.sum() > 100 and (~close).sum() > 100
    assert np.array_equal(guard[close], full[close])
    assert np.all(guard[~close] >= GUARD_REACH_M)


def _each_distance(p: NDArray[np.float64], seg: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance of one point ``[2]`` to each segment ``[S, 4]``."""
    a, ab = seg[:, :2], seg[:, 2:] - seg[:, :2]
    t = np.clip(((p - a) * ab).sum(axis=1) / np.maximum((ab**2).sum(axis=1), 1e-300), 0.0, 1.0)
    return np.hypot(*(p - a - t[:, None] * ab).T)


def test_hash_segments_lists_each_cell_its_segments_in_order() -> None:
    """Against a cell-by-cell oracle: a cell lists, in index order, every segment whose
    bounding box grown by the reach touches it (off-grid segments and boxes clipped)."""
    rng = np.random.default_rng(0)
    for _ in range(30):
        g = GridSpec(-13.3, -7.1, float(rng.choice([0.5, 1.0, 2.0])), 17, 11)
        seg = rng.uniform(-30, 30, (int(rng.integers(0, 40)), 4))
        reach = float(rng.uniform(0, 6))
        start, idx = hash_segments(seg, g, reach)
        for j in range(g.ny):
            for i in range(g.nx):
                c = j * g.nx + i
                want = [
                    s
                    for s, (ax, ay, bx, by) in enumerate(seg)
                    if g.cell_at(min(ax, bx) - reach, min(ay, by) - reach)[0] <= i
                    and g.cell_at(max(ax, bx) + reach, 0.0)[0] >= i
                    and g.cell_at(0.0, min(ay, by) - reach)[1] <= j
                    and g.cell_at(0.0, max(ay, by) + reach)[1] >= j
                ]
                assert idx[start[c] : start[c + 1]].tolist() == want


@pytest.mark.parametrize("reach", [1.8, 3.0, 8.3])
def test_orca_hash_lists_every_wall_within_reach_in_segment_order(
    star_world: World, reach: float
) -> None:
    """What ORCA's obstacle lines read: the segments of a point's cell within the reach are
    exactly all segments within the reach, in index order (so lines and their order do not
    depend on the hash's cells), from fewer segments a cell than the world's full hash."""
    w = orca_hash(star_world, reach)
    if reach < star_world.wall_reach:
        assert np.diff(w.start).mean() < 0.5 * np.diff(star_world.walls.start).mean()
    rng = np.random.default_rng(5)
    lo, hi = _wall_box(star_world)
    found = 0
    for p in rng.uniform(lo, hi, (400, 2)):
        c = int((p[1] - w.y0) / w.cell) * w.nx + int((p[0] - w.x0) / w.cell)
        listed = w.idx[w.start[c] : w.start[c + 1]]
        near = listed[_each_distance(p, w.seg[listed]) <= reach]
        every = np.flatnonzero(_each_distance(p, w.seg) <= reach)
        assert np.array_equal(near, every)
        found += len(every)
    assert found > 400


def test_guard_hash_clearances_are_exact_below_its_reach(star_world: World) -> None:
    rng = np.random.default_rng(3)
    lo, hi = _wall_box(star_world)
    pts = rng.uniform(lo, hi, (20000, 2))
    walls = star_world.walls
    assert np.diff(star_world.guard.start).mean() < 0.25 * np.diff(walls.start).mean()
    _check_guard(kernel.clearances(pts, star_world.guard), kernel.clearances(pts, walls))


def test_merged_wall_hash_and_detours_follow_the_standing_obstacles(star_world: World) -> None:
    w = star_world
    p = TemporaryObstacleParams(rate_per_h=360.0, dwell_s=[20, 40], max_standing=3)
    ob = TemporaryObstacles(w, p, 11, w.wall_reach)
    rng = np.random.default_rng(0)
    workers = ob.spots[rng.choice(len(ob.spots), 400, replace=False)]  # standing still
    tree = cKDTree(workers)
    active = np.ones(len(workers), dtype=np.bool_)
    half = 0.5 * math.hypot(*p.size_m)
    before: set[str] = set()
    checked, seen_empty_again = 0, False
    for t in range(1800):
        changed = ob.update(t, workers, active)
        now = {o.name for o in ob.standing}
        assert changed == (now != before)
        before = now
        assert len(ob.standing) <= p.max_standing
        assert all(o.t_from <= t < o.t_to for o in ob.standing)
        if not ob.standing:
            assert ob.walls is ob.base and ob.guard is w.guard and ob.detours.shape == (0, 3)
            seen_empty_again |= bool(ob.done)
            continue
        r = half + w.radius + DETOUR_MARGIN_M
        np.testing.assert_allclose(ob.detours, [(o.x, o.y, r) for o in ob.standing])
        xy = ob.detours[:, :2]
        apart = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
        assert np.all(apart[~np.eye(len(xy), dtype=bool)] >= 2 * half + p.passage_m)
        assert tree.query(xy)[0].min() >= half + w.radius + DETOUR_MARGIN_M
        if changed and len(ob.standing) >= 2 and checked < 6:
            _check_merged_hash(ob, w, rng)
            checked += 1
    assert checked == 6 and seen_empty_again
    placed = ob.placed(1800)
    assert len(placed) > 20 and ob.dropped > 0
    assert [o.t_from for o in placed] == sorted(o.t_from for o in placed)
    assert all(o.t_to <= 1800 for o in placed)
    spots = {(float(x), float(y)) for x, y in ob.spots}
    assert all((o.x, o.y) in spots for o in placed)
    assert {o.yaw_deg for o in placed} == {0.0, 90.0}
    assert all(20 <= o.t_to - o.t_from <= 40 for o in placed if o.t_to < 1800)


# --- workers walk around them --------------------------------------------------------------------
class ObstacleWatch:
    """A recorder reading the simulation's standing obstacles each second: their names, and how
    close the active workers' bodies come to their boxes."""

    def __init__(self, sim: Simulation) -> None:
        self.sim = sim
        self.failed = False
        self.standing: list[frozenset[str]] = []
        self.closest = math.inf
        self.touching = 0
        self.near = 0

    def frame(
        self, t: int, pos: NDArray[np.float64], active: NDArray[np.bool_], states: NDArray[np.int8]
    ) -> None:
        standing = self.sim.obstacles.standing
        self.standing.append(frozenset(o.name for o in standing))
        p, r = pos[active], self.sim.radius[active]
        for o in standing:
            gap = _box_gap(o, p) - r
            if gap.size:
                self.closest = min(self.closest, float(gap.min()))
                self.touching += int((gap < 0.01).sum())
                self.near += int((gap < 0.5).sum())

    def visit(self, worker: int, station: str, arrive: float, start: float, end: float) -> None:
        pass

    def close(self) -> None:
        pass


class Walkers:
    """A recorder keeping the walking workers' positions."""

    def __init__(self) -> None:
        self.failed = False
        self.pts: list[NDArray[np.float64]] = []

    def frame(
        self, t: int, pos: NDArray[np.float64], active: NDArray[np.bool_], states: NDArray[np.int8]
    ) -> None:
        self.pts.append(pos[active & (states == WALKING)].copy())

    def visit(self, worker: int, station: str, arrive: float, start: float, end: float) -> None:
        pass

    def close(self) -> None:
        pass


@pytest.fixture(scope="module")
def in_the_way(
    star_world: World, profiles: WorkerProfiles
) -> tuple[RunStats, Simulation, ObstacleWatch, RunStats]:
    """50 workers for 10 minutes without obstacles, then the same with obstacles standing where
    those walked most (the 5 % of the candidate spots with the most walking worker-seconds
    within 1 m): the run, the simulation, its watch, and the run without."""
    base = Simulation(star_world, profiles, 50, 2, _params(NONE))
    walkers = Walkers()
    base_stats = base.run(600, walkers)
    sim = Simulation(star_world, profiles, 50, 2, _params(MANY))
    traffic = cKDTree(np.concatenate(walkers.pts)).query_ball_point(sim.obstacles.spots, 1.0)
    counts = np.array([len(c) for c in traffic])
    sim.obstacles.spots = sim.obstacles.spots[counts >= np.quantile(counts, 0.95)]
    watch = ObstacleWatch(sim)
    return sim.run(600, watch), sim, watch, base_stats


def test_workers_walk_around_standing_obstacles(
    star_world: World, in_the_way: tuple[RunStats, Simulation, ObstacleWatch, RunStats]
) -> None:
    stats, sim, watch, base_stats = in_the_way
    placed = sim.obstacles.placed(600)
    assert len(placed) >= 8 and stats.temporary_placed == len(placed)
    assert max(o.t_to for o in placed) == 600  # the ones standing at the end end with the run
    for t, names in enumerate(watch.standing):  # what the frame saw is what the run records
        assert names == {o.name for o in placed if o.t_from <= t < o.t_to}
    assert watch.near > 50  # the obstacles stood in the way
    assert watch.closest > -1e-6  # no body ever overlapped a box
    assert watch.touching == 0  # the detours keep walkers off, not only the wall guard
    s, base = stats.summary(star_world), base_stats.summary(star_world)
    assert s["wall_penetrations"] == 0 and s["guard_cuts"] == 0
    assert base["temporary_obstacles"] == 0 and base["cycles_mean"] > 0.4
    assert s["cycles_mean"] > 0.7 * base["cycles_mean"]
    assert s["stuck_events"] <= base["stuck_events"] + 2


# --- the detour steering ----------------------------------------------------------------------
def _detour(
    p: tuple[float, float], u: tuple[float, float], disks: list[tuple[float, float, float]]
) -> NDArray[np.float64]:
    """The kernel's detour of heading ``u`` at ``p`` past the disks ``(cx, cy, R)``."""
    return np.array(kernel._detour.py_func(p[0], p[1], u[0], u[1], np.array(disks).reshape(-1, 3)))


def _rot(v: NDArray[np.float64] | tuple[float, float], a: float) -> NDArray[np.float64]:
    c, s = math.cos(a), math.sin(a)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


@pytest.mark.parametrize("angle", [0.0, 1.1, -2.5])
def test_a_walker_heading_at_a_detour_disk_turns_to_its_tangent(angle: float) -> None:
    p = np.array([2.0, -1.0])
    u = _rot((1.0, 0.0), angle)
    big_r = 1.0

    def disk(local: tuple[float, float]) -> tuple[float, float, float]:
        c = p + _rot(local, angle)
        return (float(c[0]), float(c[1]), big_r)

    def turned(local: tuple[float, float]) -> NDArray[np.float64]:
        return _detour((p[0], p[1]), (u[0], u[1]), [disk(local)])

    for local, right in (((3.0, 0.0), True), ((2.5, 0.4), True), ((2.5, -0.4), False)):
        h = turned(local)
        o = np.array(disk(local)[:2]) - p
        d = float(np.hypot(*o))
        assert math.isclose(float(np.hypot(*h)), 1.0)
        assert math.isclose(float(h @ o) / d, math.cos(math.asin(big_r / d)), abs_tol=1e-12)
        cross = float(u[0] * h[1] - u[1] * h[0])
        assert (cross < 0) == right  # passes on the right of a disk ahead or to the left
        assert math.isclose(abs(float(h[0] * o[1] - h[1] * o[0])), big_r)  # the tangent line
    # from inside the disk: along its edge, on the right when the centre is ahead-left
    h = turned((0.5, 0.2))
    o = _rot((0.5, 0.2), angle)
    assert math.isclose(float(h @ o), 0.0, abs_tol=1e-12) and float(u[0] * h[1] - u[1] * h[0]) < 0
    # behind, too far ahead (beyond R + the look-ahead), or passing clear: the heading stays
    for local in ((-2.0, 0.0), (big_r + kernel.DETOUR_LOOKAHEAD_M + 0.01, 0.0), (2.0, 1.01)):
        np.testing.assert_allclose(turned(local), u, rtol=0, atol=0)
    near = (big_r + kernel.DETOUR_LOOKAHEAD_M - 0.01, 0.0)
    assert not np.allclose(turned(near), u)
    # a disk out of the way, listed first, changes nothing
    np.testing.assert_allclose(
        _detour((p[0], p[1]), (u[0], u[1]), [disk((-3.0, 0.0)), disk((3.0, 0.0))]),
        turned((3.0, 0.0)),
    )


def _one_walker(
    box: tuple[float, float, float, float, float], detour: bool, seconds: int = 20
) -> tuple[NDArray[np.float64], float]:
    """One walker from (0, 0) along +x (a direction field of +x everywhere, goal far ahead) past
    the box ``(x, y, length, width, yaw)`` on an empty floor: its track ``[steps, 2]`` and the
    least distance between its body and the box."""
    x, y, length, width, yaw = box
    seg = np.asarray(box_segments(box_corners(x, y, length, width, yaw)))
    g = GridSpec.covering(-10.0, -10.0, 40.0, 10.0, 2.0)
    start, idx = hash_segments(seg, g, 8.3)
    walls = kernel.WallHash(seg, start, idx, g.x0, g.y0, g.cell, g.nx, g.ny)
    nav = GridSpec.covering(-10.0, -10.0, 40.0, 10.0, 0.5)
    dirs = np.zeros((1, nav.ny + 1, nav.nx + 1, 2))
    dirs[..., 0] = 1.0
    fields = kernel.DirectionFields(dirs, nav.x0, nav.y0, nav.cell)
    crowd = kernel.Crowd(
        np.zeros((1, 2)), np.zeros((1, 2)), np.ones(1, dtype=np.bool_),
        np.full(1, kernel.MODE_FIELD), np.zeros(1, dtype=np.int64), np.array([[35.0, 0.0]]),
        np.full(1, 1.2), np.full(1, 0.3), np.zeros(1, dtype=np.bool_),
    )  # fmt: skip
    params = kernel.StepParams(0.2, 1, 3.0, 8, 2.0, 1.0, 0.35, 1.0)
    big_r = 0.5 * math.hypot(length, width) + 0.3 + DETOUR_MARGIN_M
    disks = np.array([[x, y, big_r]]) if detour else np.zeros((0, 3))
    track = []
    for _ in range(seconds * 5):
        assert kernel.step(crowd, fields, walls, walls, params, disks) == 0
        track.append(crowd.pos[0].copy())
    pts = np.array(track)
    gap = _box_gap(PlacedObstacle("b", "pallet", x, y, length, width, yaw, 0, 1), pts) - 0.3
    return pts, float(gap.min())


@pytest.mark.parametrize("yaw", [0.0, 90.0])
def test_one_walker_gets_past_a_box_on_its_way(yaw: float) -> None:
    track, gap = _one_walker((6.0, 0.0, 1.2, 0.8, yaw), detour=True)
    assert track[-1, 0] > 6.0 + 0.6 + 0.3 + 5.0  # well beyond the box
    assert gap > 0.05  # never touched it
    assert track[:, 1].min() < -1.0 and track[:, 1].max() <= 1e-12  # round it on the right
    # without its detour disk the walker runs into the box and stays there (ORCA and the guard
    # only keep it off)
    stuck, gap = _one_walker((6.0, 0.0, 1.2, 0.8, yaw), detour=False)
    assert stuck[-1, 0] < 6.0 and gap > -1e-6


# --- what a run records -------------------------------------------------------------------------
def test_recorded_objects_are_the_box_cells(star_world: World) -> None:
    grid = GridSpec(-10.0, -10.0, 1.0, 20, 20)
    placed = [
        PlacedObstacle("pallet0", "pallet", 0.3, 0.2, 1.2, 0.8, 0.0, 0, 30),
        PlacedObstacle("pallet1", "pallet", 5.5, -3.25, 1.2, 0.8, 90.0, 10, 20),
        PlacedObstacle("cart2", "cart", 9.9, 9.9, 1.2, 0.8, 0.0, 15, 16),  # a corner on the grid
        PlacedObstacle("pallet3", "pallet", 50.0, 0.0, 1.2, 0.8, 0.0, 5, 8),  # off the grid
    ]
    got = recorded_objects(placed, grid)
    assert got.n_cells == grid.n_cells
    assert [o.name for o in got.objects] == ["pallet0", "pallet1", "cart2"]
    for o in placed[:3]:
        rec = next(r for r in got.objects if r.name == o.name)
        assert (rec.kind, rec.t_from, rec.t_to) == (o.kind, o.t_from, o.t_to)
        assert rec.cells == tuple(box_cells(grid, o.x, o.y, o.length, o.width, o.yaw_deg))
    assert len(got.objects[0].cells) == 4 and len(got.objects[1].cells) == 2
    assert got.objects[2].cells == (grid.n_cells - 1,)


@pytest.fixture(scope="module")
def recorded(
    star_world: World, profiles: WorkerProfiles, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, GridSpec, dict[str, object]]:
    """A run of 40 workers for 5 minutes with obstacles, trajectories recorded: its folder
    (``<tmp>/star_factory/r0``), heatmap grid and metrics."""
    grid = star_world.layout.heatmap_grid(1.0, (-50.0, -50.0, 50.0, 50.0))
    run = tmp_path_factory.mktemp("runs") / "star_factory" / "r0"
    spec = RunSpec(star_world, profiles, 40, 6, 300, _params(MANY))
    return run, grid, simulate_run(spec, Recording(run, grid, trajectories=True))


def test_a_run_records_its_temporary_objects(
    star_world: World,
    profiles: WorkerProfiles,
    recorded: tuple[Path, GridSpec, dict[str, object]],
    tmp_path: Path,
) -> None:
    run, grid, summary = recorded
    hf = HeatmapFile(run / "heatmaps.parquet")
    assert hf.meta.temporary_objects and (run / TEMPORARY_FILE).is_file()
    sim = Simulation(star_world, profiles, 40, 6, _params(MANY))  # the same run again
    sim.run(300, Recorders())
    placed = sim.obstacles.placed(300)
    assert len(placed) >= 3 and summary["temporary_obstacles"] == len(placed)
    assert hf.temporary() == recorded_objects(placed, grid)
    assert len(hf.temporary()) == len(placed)  # none off the grid
    # rate 0: the metadata says none, and no file lists them
    off = tmp_path / "star_factory" / "r1"
    summary = simulate_run(
        RunSpec(star_world, profiles, 40, 6, 60, _params(NONE)), Recording(off, grid)
    )
    hf = HeatmapFile(off / "heatmaps.parquet")
    assert not hf.meta.temporary_objects and not (off / TEMPORARY_FILE).exists()
    assert hf.temporary() == TemporaryObjects(grid.n_cells) and summary["temporary_obstacles"] == 0


# --- parameters ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "bad",
    [
        {"rate_per_h": -1.0},
        {"rate_per_h": float("inf")},  # would never stop drawing arrivals
        {"rate_per_h": 7200.0},
        {"size_m": [float("nan"), 1.0]},
        {"passage_m": float("inf")},
        {"dwell_s": [600, 120]},
        {"dwell_s": [0, 10]},
        {"size_m": [1.2, 0.0]},
        {"size_m": [-1.0, 0.8]},
        {"size_m": [1.2]},
        {"kind": "forklift"},
        {"max_standing": 0},
        {"passage_m": 0.0},
        {"rate": 24.0},
    ],
)
def test_bad_obstacle_parameters_are_refused(bad: dict[str, object]) -> None:
    with pytest.raises(ValidationError):
        TemporaryObstacleParams(**bad)  # type: ignore[arg-type]
    with pytest.raises(ValidationError):
        SimParams.model_validate({"temporary_obstacles": bad})
    assert TemporaryObstacleParams(kind="cart", dwell_s=[5, 5]).dwell_s == [5, 5]


# --- the GIF -----------------------------------------------------------------------------------
def _dark(img: Image.Image, px: tuple[int, int]) -> bool:
    """Whether the 3×3 pixels around ``(column, row)`` of a frame are dark."""
    rgb = np.asarray(img.convert("RGB"), dtype=np.int64)
    c, r = px
    return bool(rgb[r - 1 : r + 2, c - 1 : c + 2].max() < 60)


def _pixels(fig: Figure, ax: Axes, xy: NDArray[np.float64]) -> list[tuple[int, int]]:
    """``(column, row)`` of the world points ``[M, 2]`` in the figure's canvas (a GIF frame)."""
    fig.canvas.draw()
    height = fig.canvas.get_width_height()[1]
    px = ax.transData.transform(xy)
    plt.close(fig)
    return [(round(float(c)), round(height - float(r))) for c, r in px]


def test_the_gifs_show_the_obstacles_standing(
    recorded: tuple[Path, GridSpec, dict[str, object]], tmp_path: Path
) -> None:
    run, grid, _ = recorded
    first = HeatmapFile(run / "heatmaps.parquet").temporary().objects[0]
    assert 1 <= first.t_from <= 15  # the seed puts one early: short GIFs show it
    seconds = first.t_from + 3
    cells = np.array(first.cells)
    xy = grid.cell * np.stack([cells % grid.nx + 0.5, cells // grid.nx + 0.5], axis=1)
    xy += (grid.x0, grid.y0)  # the centres of its cells
    written = render.render_run(run, STAR_XML, tmp_path, seconds)
    assert [p.name for p in written] == ["star_factory_r0.gif", "star_factory_r0_average.png"]
    pixels = _pixels(*render.workers_axes(read_objects_xml(STAR_XML, layout_id="star_factory")), xy)
    with Image.open(written[0]) as gif:
        assert gif.n_frames == seconds
        gif.seek(first.t_from - 1)
        assert not any(_dark(gif, px) for px in pixels)
        gif.seek(first.t_from)
        assert sum(_dark(gif, px) for px in pixels) >= len(pixels) - 1  # a walker may hide one
    # the heatmap GIF (a run without trajectories) likewise
    bare = tmp_path / "bare" / "star_factory" / "r0"
    bare.mkdir(parents=True)
    for name in ("heatmaps.parquet", TEMPORARY_FILE):
        (bare / name).write_bytes((run / name).read_bytes())
    gif_path = render.render_run(bare, STAR_XML, tmp_path / "bare", seconds)[0]
    fig, ax = plt.subplots(figsize=HEATMAP_FIGSIZE)
    draw_heatmap(ax, np.zeros(grid.shape), grid, None, 3.0, None)
    pixels = _pixels(fig, ax, xy)
    with Image.open(gif_path) as gif:
        assert gif.n_frames == seconds
        gif.seek(first.t_from - 1)
        assert not any(_dark(gif, px) for px in pixels)
        gif.seek(first.t_from)
        assert all(_dark(gif, px) for px in pixels)
