"""The repaired field against a full recomputation, over random cost and goal changes."""

from __future__ import annotations

import numpy as np
import pytest

from heatfleet.grid import GridSpec
from heatfleet.planning.fields import (
    PlanningError,
    distance_field,
    nodes_around,
)
from heatfleet.planning.goals import point_goal
from heatfleet.planning.repair import FieldRepair, Replanner


def _world(rng: np.random.Generator, g: GridSpec) -> np.ndarray:
    cost = 1 + 4 * rng.random(g.shape)
    cost[rng.random(g.shape) < 0.12] = np.inf
    cost[4:20, g.nx // 2] = np.inf  # a wall with gaps
    return cost


def _change(rng: np.random.Generator, cost: np.ndarray, n: int) -> np.ndarray:
    """``n`` random cells made dearer, cheaper, blocked or opened, some in blobs (workers)."""
    new = cost.copy()
    ny, nx = cost.shape
    for _ in range(n):
        j, i = int(rng.integers(ny)), int(rng.integers(nx))
        r = int(rng.integers(0, 3))
        patch = new[max(j - r, 0) : j + r + 1, max(i - r, 0) : i + r + 1]
        kind = rng.integers(4)
        if kind == 0:
            patch[np.isfinite(patch)] *= 1 + 5 * rng.random()
        elif kind == 1:
            patch[np.isfinite(patch)] = 1 + rng.random()
        elif kind == 2:
            patch[:] = np.inf
        else:
            patch[:] = 1 + 3 * rng.random(patch.shape)
    return new


def _same(a: np.ndarray, b: np.ndarray) -> None:
    assert np.array_equal(np.isinf(a), np.isinf(b))
    fin = np.isfinite(a)
    np.testing.assert_allclose(a[fin], b[fin], rtol=0, atol=1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_repairs_equal_full_recomputations(seed: int) -> None:
    rng = np.random.default_rng(seed)
    g = GridSpec(0, 0, 0.5, 31, 23)
    cost = _world(rng, g)
    gi, gj = 3, 3
    cost[gj, gi] = 1.0
    goal = point_goal(g, cost, (gi + 0.5) * g.cell, (gj + 0.5) * g.cell)
    rep = FieldRepair(cost, goal, g.cell)
    _same(rep.update(), distance_field(cost, goal, g.cell))
    for step in range(25):
        cost = _change(rng, cost, int(rng.integers(1, 8)))
        cost[gj, gi] = 1.0 + (step % 3)  # the goal's cell changes too, and with it its values
        goal = point_goal(g, cost, (gi + 0.5) * g.cell, (gj + 0.5) * g.cell)
        _same(rep.update(cost, goal), distance_field(cost, goal, g.cell))


@pytest.mark.parametrize("seed", range(6))
def test_focused_repairs_hold_the_full_values_where_they_are_read(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    g = GridSpec(0, 0, 1.0, 40, 30)
    cost = _world(rng, g)
    cost[25, 35] = 1.0
    goal = point_goal(g, cost, 35.5, 25.5)
    rep = FieldRepair(cost, goal, g.cell)
    x, y = 3.5, 3.5
    partial = []
    for _ in range(30):
        cost = _change(rng, cost, int(rng.integers(1, 10)))
        cost[25, 35] = 1.0
        near = nodes_around(g, x, y, 2.0)
        got = rep.update(cost, settle=near)
        full = distance_field(cost, goal, g.cell)
        np.testing.assert_allclose(got[near], full[near], rtol=0, atol=1e-9)
        fin = np.isfinite(got)
        np.testing.assert_allclose(got[fin], full[fin], rtol=0, atol=1e-9)  # others: full or inf
        partial.append(fin.sum() / np.isfinite(full).sum())
        x, y = min(x + rng.random(), 38.0), min(y + rng.random(), 28.0)  # the robot moves on
    assert min(partial) < 0.9  # it stopped short of the whole field


def test_a_small_change_is_repaired_in_a_fraction_of_a_fresh_solve() -> None:
    """A robot far from the goal, a crowd gathering near it: the repair processes a fraction
    of the nodes a fresh (focused) solve does, and nothing when nothing changed."""
    g = GridSpec(0, 0, 1.0, 80, 60)
    cost = np.ones(g.shape)
    goal = point_goal(g, cost, 75.5, 55.5)
    near = nodes_around(g, 5.5, 5.5, 2.0)
    crowd = cost.copy()
    crowd[10:14, 10:14] = 8.0
    fresh = FieldRepair(crowd, goal, g.cell)
    fresh.update(settle=near)
    rep = FieldRepair(cost, goal, g.cell)
    rep.update(settle=near)
    got = rep.update(crowd, settle=near)
    np.testing.assert_allclose(got[near], distance_field(crowd, goal)[near], rtol=0, atol=1e-9)
    assert not rep.fresh and rep.expanded < 0.2 * fresh.expanded, (rep.expanded, fresh.expanded)
    rep.update(crowd, settle=near)
    assert rep.expanded == 0  # nothing changed, nothing to do


def test_a_repair_dearer_than_a_fresh_solve_starts_afresh() -> None:
    """A change at the goal moves every value: the repair gives up for a fresh solve, and the
    field is still exact."""
    g = GridSpec(0, 0, 1.0, 40, 30)
    cost = np.ones(g.shape)
    goal = point_goal(g, cost, 35.5, 25.5)
    rep = FieldRepair(cost, goal, g.cell)
    rep.update()
    dear = cost.copy()
    dear[20:30, 30:40] = 3.0  # the whole neighbourhood of the goal
    goal = point_goal(g, dear, 35.5, 25.5)
    got = rep.update(dear, goal)
    assert rep.fresh
    np.testing.assert_allclose(got, distance_field(dear, goal), rtol=0, atol=1e-9)


def test_a_replanner_recomputes_or_repairs_to_the_same_fields() -> None:
    rng = np.random.default_rng(5)
    g = GridSpec(0, 0, 1.0, 40, 30)
    cost = _world(rng, g)
    cost[25, 35] = 1.0
    goal = point_goal(g, cost, 35.5, 25.5)
    plans = {mode: Replanner(mode) for mode in ("recompute", "repair")}
    for t in range(15):
        cost = _change(rng, cost, 3)
        cost[25, 35] = 1.0
        near = nodes_around(g, 3.5 + t, 3.5 + t / 2, 2.0)
        a, b = (plans[m].fields([("robot", cost, goal, near)])[0] for m in plans)
        np.testing.assert_allclose(a[near], b[near], rtol=0, atol=1e-9)
    with pytest.raises(PlanningError, match="twice in one call"):
        plans["repair"].fields([("r", cost, goal, None), ("r", cost, goal, None)])
    with pytest.raises(PlanningError, match="recomputes or repairs"):
        Replanner("guess")  # type: ignore[arg-type]


def test_bad_updates_are_refused_and_leave_the_field() -> None:
    g = GridSpec(0, 0, 1.0, 10, 8)
    cost = np.ones(g.shape)
    goal = point_goal(g, cost, 2.5, 2.5)
    rep = FieldRepair(cost, goal)
    before = rep.update()
    with pytest.raises(PlanningError, match="keep the shape"):
        rep.update(np.ones((8, 9)))
    bad = cost.copy()
    bad[1, 2] = np.nan
    with pytest.raises(PlanningError, match=r"NaN at cell \(i=2, j=1\)"):
        rep.update(bad)
    with pytest.raises(PlanningError, match="node shape"):
        rep.update(goal=np.zeros((3, 3)))
    with pytest.raises(PlanningError, match="the goal has no node"):
        rep.update(cost * 2, np.full(goal.shape, np.inf))  # the new costs are not taken either
    np.testing.assert_array_equal(rep.update(), before)
