"""Distance fields against exact references: Euclidean, visibility graphs, scikit-fmm."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest
import shapely
import skfmm

from heatfleet.grid import GridSpec
from heatfleet.lattice import sample
from heatfleet.planning.fields import PlanningError, distance_field, distance_fields, nodes_around
from heatfleet.planning.goals import cells_goal, point_goal
from heatfleet.planning.paths import direction_field, extract_path


def _empty_errors(method: str, n: int = 100) -> tuple[float, float]:
    g = GridSpec(0, 0, 1.0, n, n)
    cost = np.ones(g.shape)
    gx, gy = 50.3, 50.6
    field = distance_field(cost, point_goal(g, cost, gx, gy), 1.0, method)  # type: ignore[arg-type]
    jj, ii = np.mgrid[0 : n + 1, 0 : n + 1]
    d = np.hypot(ii - gx, jj - gy)
    far = d >= 5
    rel = np.abs(field[far] - d[far]) / d[far]
    return float(rel.mean()), float(rel.max())


def test_field_dstar_matches_euclidean_distance_on_an_empty_grid() -> None:
    mean, worst = _empty_errors("field_dstar")
    assert mean < 0.006 and worst < 0.025  # measured: 0.43 % mean, 1.7 % max
    d_mean, d_worst = _empty_errors("dijkstra8")
    assert d_mean > 0.03 and d_worst > 0.07  # the 8-connected graph is several percent off
    assert mean < d_mean / 5


def test_cell_size_scales_the_field() -> None:
    g1, g2 = GridSpec(0, 0, 1.0, 30, 30), GridSpec(0, 0, 0.5, 30, 30)
    cost = np.ones(g1.shape)
    f1 = distance_field(cost, cells_goal(g1, cost, [0]), 1.0)
    f2 = distance_field(cost, cells_goal(g2, cost, [0]), 0.5)
    np.testing.assert_allclose(f2, f1 / 2)
    np.testing.assert_allclose(distance_field(cost * 3, cells_goal(g1, cost, [0]), 1.0), f1 * 3)


def _visibility_shortest(rects: list[tuple[float, float, float, float]], a, b, bounds) -> float:  # type: ignore[no-untyped-def]
    """Exact shortest path among axis-aligned rectangular obstacles inside the map
    ``[0, bounds[0]] × [0, bounds[1]]`` (visibility graph)."""
    shrunk = [shapely.box(*r).buffer(-1e-7, join_style="mitre") for r in rects]
    corners = [
        (x, y) for x0, y0, x1, y1 in rects for x, y in ((x0, y0), (x1, y0), (x0, y1), (x1, y1))
    ]
    pts = [a, b] + [(x, y) for x, y in corners if 0 <= x <= bounds[0] and 0 <= y <= bounds[1]]

    def visible(p, q) -> bool:  # type: ignore[no-untyped-def]
        seg = shapely.LineString([p, q])
        return not any(seg.intersects(s) for s in shrunk)

    dist = {0: 0.0}
    heap = [(0.0, 0)]
    done = set()
    while heap:
        d, k = heapq.heappop(heap)
        if k in done:
            continue
        if k == 1:
            return d
        done.add(k)
        for m, q in enumerate(pts):
            if m not in done and visible(pts[k], q):
                nd = d + math.dist(pts[k], q)
                if nd < dist.get(m, math.inf):
                    dist[m] = nd
                    heapq.heappush(heap, (nd, m))
    return math.inf


MAPS = {
    "wall": [(20, 5, 21, 25)],
    "zigzag": [(12, 0, 14, 20), (26, 10, 28, 30)],
    "box": [(15, 10, 25, 20)],
    "corridor": [(0, 12, 30, 14), (10, 16, 40, 18)],
}


@pytest.mark.parametrize("name", sorted(MAPS))
def test_field_matches_the_visibility_graph(name: str) -> None:
    g = GridSpec(0, 0, 1.0, 40, 30)
    cost = np.ones(g.shape)
    for x0, y0, x1, y1 in MAPS[name]:
        cost[y0:y1, x0:x1] = np.inf
    start, goal = (3.5, 3.5), (36.5, 26.5)
    # obstacles that touch the map's edge continue beyond it: no path squeezes past them there
    grown = [
        (x0 - (x0 == 0), y0 - (y0 == 0), x1 + (x1 == 40), y1 + (y1 == 30))
        for x0, y0, x1, y1 in MAPS[name]
    ]
    exact = _visibility_shortest(grown, start, goal, (40, 30))
    errors = {}
    for method in ("field_dstar", "dijkstra8"):
        field = distance_field(cost, point_goal(g, cost, *goal), 1.0, method)  # type: ignore[arg-type]
        errors[method] = (float(sample(field, g, *start)) - exact) / exact
    assert abs(errors["field_dstar"]) < 0.02, errors
    assert errors["field_dstar"] < errors["dijkstra8"]
    field = distance_field(cost, point_goal(g, cost, *goal), 1.0)
    path = extract_path(field, cost, g, start, goals=[goal])
    assert exact <= path.length + 1e-6 and path.length < exact * 1.03
    i, j = g.cell_of(path.points[:, 0], path.points[:, 1])
    assert np.isfinite(cost[np.clip(j, 0, 29), np.clip(i, 0, 39)]).all()  # never in an obstacle


def test_field_matches_scikit_fmm_on_a_weighted_map() -> None:
    n = 100
    g = GridSpec(0, 0, 1.0, n, n)
    xs, ys = g.cell_centers()
    cost = (
        1
        + 3 * np.exp(-((xs - 40) ** 2 + (ys - 60) ** 2) / 200)
        + 2 * np.exp(-((xs - 70) ** 2 + (ys - 30) ** 2) / 100)
    )
    gx, gy = 20.5, 20.5
    phi = np.hypot(xs - gx, ys - gy) - 0.5
    fmm = skfmm.travel_time(phi, speed=1 / cost, dx=1.0, order=2) + 0.5 * cost[20, 20]
    far = np.hypot(xs - gx, ys - gy) > 5
    rel = {}
    for method in ("field_dstar", "dijkstra8"):
        field = distance_field(cost, point_goal(g, cost, gx, gy), 1.0, method)  # type: ignore[arg-type]
        rel[method] = np.abs(sample(field, g, xs, ys)[far] - fmm[far]) / fmm[far]
    assert np.median(rel["field_dstar"]) < 0.01 and np.percentile(rel["field_dstar"], 95) < 0.025
    assert np.median(rel["dijkstra8"]) > 3 * np.median(rel["field_dstar"])


def test_fields_on_threads_equal_the_fields_one_by_one() -> None:
    g = GridSpec(0, 0, 0.5, 60, 40)
    rng = np.random.default_rng(4)
    costs = [1 + 5 * rng.random(g.shape) for _ in range(5)]
    for c in costs:
        c[10:30, 25] = np.inf
    goals = [point_goal(g, c, 2.25 + 5 * k, 3.25 + 3 * k) for k, c in enumerate(costs)]
    alone = [distance_field(c, q, g.cell) for c, q in zip(costs, goals, strict=True)]
    for threads in (1, 2, 8):
        together = distance_fields(list(zip(costs, goals, strict=True)), g.cell, threads=threads)
        assert all(np.array_equal(a, b) for a, b in zip(alone, together, strict=True)), threads
    assert distance_fields([], g.cell, threads=2) == []
    bad = costs[1].copy()
    bad[3, 4] = -1.0
    with pytest.raises(PlanningError, match=r"cell \(i=4, j=3\)"):
        distance_fields([(costs[0], goals[0]), (bad, goals[1])], g.cell, threads=2)


def test_paths_bend_around_expensive_cells() -> None:
    g = GridSpec(0, 0, 1.0, 40, 20)
    cheap = np.ones(g.shape)
    crowded = cheap.copy()
    crowded[5:15, 15:25] = 20.0  # a crowded area between start and goal
    for cost, detour in ((cheap, False), (crowded, True)):
        field = distance_field(cost, point_goal(g, cost, 35.5, 10.5), 1.0)
        path = extract_path(field, cost, g, (4.5, 10.5), goals=[(35.5, 10.5)])
        core = (path.points[:, 0] > 16) & (path.points[:, 0] < 24)
        inside = core & (np.abs(path.points[:, 1] - 10) < 4)  # well inside, not along its rim
        assert inside.any() != detour, path.points[core]


def test_direction_field_points_downhill() -> None:
    g = GridSpec(0, 0, 1.0, 20, 20)
    cost = np.ones(g.shape)
    field = distance_field(cost, point_goal(g, cost, 10.5, 10.5), 1.0)
    d = direction_field(field, g)
    norms = np.hypot(d[..., 0], d[..., 1])
    assert np.allclose(norms[norms > 0], 1.0)
    # at (2.5, 10.5) the way to the goal is +x
    assert d[10, 2, 0] > 0.99


def test_unreachable_and_bad_inputs() -> None:
    g = GridSpec(0, 0, 1.0, 10, 10)
    cost = np.ones(g.shape)
    cost[:, 5] = np.inf  # a wall splits the map
    field = distance_field(cost, point_goal(g, cost, 8.5, 5.5), 1.0)
    assert np.isinf(sample(field, g, 2.5, 5.5))
    with pytest.raises(PlanningError, match="unreachable"):
        extract_path(field, cost, g, (2.5, 5.5))
    with pytest.raises(PlanningError, match="obstacle"):
        point_goal(g, cost, 5.5, 5.5)
    with pytest.raises(PlanningError, match="off the grid"):
        point_goal(g, cost, 15.0, 5.5)
    with pytest.raises(PlanningError, match="obstacle"):
        extract_path(field, cost, g, (5.5, 2.5))
    bad = cost.copy()
    bad[2, 3] = np.nan
    with pytest.raises(PlanningError, match=r"NaN at cell \(i=3, j=2\)"):
        distance_field(bad, point_goal(g, cost, 8.5, 5.5))
    bad[2, 3] = -1
    with pytest.raises(PlanningError, match=r"must be > 0 .* got -1.0 at cell \(i=3, j=2\)"):
        distance_field(bad, point_goal(g, cost, 8.5, 5.5))
    with pytest.raises(PlanningError, match="every goal cell is an obstacle"):
        cells_goal(g, cost, [5])
    with pytest.raises(PlanningError, match="node shape"):
        distance_field(cost, np.zeros((3, 3)))


def test_a_field_settled_around_a_point_is_the_full_field_there() -> None:
    g = GridSpec(0, 0, 1.0, 50, 40)
    rng = np.random.default_rng(7)
    cost = 1 + 9 * rng.random(g.shape)
    cost[5:35, 20] = np.inf  # a wall with a gap at the top
    cost[rng.random(g.shape) < 0.05] = np.inf
    for _ in range(20):
        free = np.argwhere(np.isfinite(cost))
        (gj, gi), (rj, ri) = free[rng.integers(len(free), size=2)]
        goal = point_goal(g, cost, gi + 0.5, gj + 0.5)
        full = distance_field(cost, goal, g.cell)
        near = nodes_around(g, ri + 0.5, rj + 0.5, 1.5)
        (part,) = distance_fields([(cost, goal)], g.cell, settle=[near])
        settled = np.isfinite(part)
        assert np.array_equal(part[near], full[near])  # exactly, on every node it reads
        assert np.array_equal(part[settled], full[settled])
        if full[rj, ri] < np.percentile(full[np.isfinite(full)], 50):
            assert settled.sum() < 0.9 * np.isfinite(full).sum()  # it stopped early
    with pytest.raises(PlanningError, match="settle mask must have the node shape"):
        distance_fields([(cost, goal)], g.cell, settle=[near[:-1]])


def test_nodes_around_a_point_are_its_boxs_cell_corners() -> None:
    g = GridSpec(0, 0, 1.0, 10, 8)
    m = nodes_around(g, 0.5, 3.5, 1.0)  # cells i -1..1 (clipped to 0..1), j 2..4
    assert m.shape == (9, 11) and m.sum() == 3 * 4
    assert m[2:6, 0:3].all()
