"""Kinematics: exact straight moves, sliding along walls, never through a blocked cell or a
wall corner (checked on random maps), goal stops, diagonal pinches closed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heatfleet.grid import GridSpec
from heatfleet.rl.motion import (
    N_HEADINGS,
    Stride,
    best_heading,
    close_pinches,
    heading_index,
    look_ahead_reach,
    move,
)

GRID = GridSpec(0.0, 0.0, 1.0, 12, 12)
FAR = (-100.0, -100.0)


def _free_map(seed: int, density: float = 0.3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.random(GRID.shape) < density


def _cell_blocked(blocked: np.ndarray, x: float, y: float) -> bool:
    i, j = math.floor(x), math.floor(y)
    return not (0 <= i < GRID.nx and 0 <= j < GRID.ny) or bool(blocked[j, i])


def test_straight_moves_are_exact_in_free_space() -> None:
    blocked = np.zeros(GRID.shape, dtype=bool)
    for k in range(N_HEADINGS):
        m = move(GRID, blocked, 6.0, 6.0, k, Stride(1.0, 0.25, FAR, 0.5))
        assert math.hypot(m.x - 6.0, m.y - 6.0) == pytest.approx(1.0)
        assert math.atan2(m.y - 6.0, m.x - 6.0) == pytest.approx(
            math.atan2(math.sin(k * math.pi / 18), math.cos(k * math.pi / 18))
        )
        assert not m.bumped and not m.reached


def test_heading_index_rounds_to_the_nearest_ten_degrees() -> None:
    assert heading_index(1.0, 0.0) == 0
    assert heading_index(0.0, 1.0) == 9
    assert heading_index(-1.0, -1e-9) == 18
    assert heading_index(math.cos(math.radians(14.9)), math.sin(math.radians(14.9))) == 1
    assert heading_index(math.cos(math.radians(-4.0)), math.sin(math.radians(-4.0))) == 0


def test_a_wall_ahead_slides_the_robot_along_it() -> None:
    blocked = np.zeros(GRID.shape, dtype=bool)
    blocked[:, 7] = True  # a wall x in [7, 8)
    m = move(GRID, blocked, 6.5, 3.5, 2, Stride(1.0, 0.25, FAR, 0.5))  # 20 degrees into the wall
    assert m.bumped and m.x < 7.0
    assert m.y > 3.5 + 0.3  # it kept the component along the wall
    head_on = move(GRID, blocked, 6.5, 3.5, 0, Stride(1.0, 0.25, FAR, 0.5))
    assert head_on.bumped and head_on.x == pytest.approx(6.75) and head_on.y == pytest.approx(3.5)


def test_no_corner_cutting_between_two_diagonal_blocks() -> None:
    blocked = np.zeros(GRID.shape, dtype=bool)
    blocked[6, 5] = blocked[5, 6] = True  # cells (5, 6) and (6, 5) touch at the corner (6, 6)
    m = move(
        GRID, blocked, 5.5, 5.5, 4 + 1, Stride(2.0, 0.25, FAR, 0.5)
    )  # 50 degrees, through (6, 6)
    assert math.floor(m.x) == 5 and math.floor(m.y) == 5  # still in the cell below-left
    assert m.bumped


@pytest.mark.parametrize("seed", range(20))
def test_random_moves_never_enter_a_blocked_cell(seed: int) -> None:
    """Every sub-step, sampled finely along its segment, stays in free cells (so no cut
    corner either): a move is replayed one sub-step at a time."""
    blocked = _free_map(seed)
    rng = np.random.default_rng(seed + 100)
    free = np.argwhere(~blocked)
    j, i = free[rng.integers(len(free))]
    x, y = i + rng.random(), j + rng.random()
    for _ in range(200):
        k = int(rng.integers(N_HEADINGS))
        m = move(GRID, blocked, x, y, k, Stride(0.25, 0.25, FAR, 0.5))
        for s in np.linspace(0, 1, 101):
            assert not _cell_blocked(blocked, x + s * (m.x - x), y + s * (m.y - y)), (x, y, k)
        x, y = m.x, m.y


def test_a_move_stops_at_the_goal() -> None:
    blocked = np.zeros(GRID.shape, dtype=bool)
    m = move(GRID, blocked, 2.0, 2.0, 0, Stride(1.0, 0.25, (2.6, 2.0), 0.5))
    assert m.reached and m.x == pytest.approx(2.25)


@pytest.mark.parametrize("seed", range(10))
def test_close_pinches_leaves_no_diagonal_pinch(seed: int) -> None:
    blocked = _free_map(seed, 0.35)
    keep = np.zeros_like(blocked)
    keep[~blocked] = np.random.default_rng(seed).random(int((~blocked).sum())) < 0.2
    out = close_pinches(blocked, keep)
    a, c, d, e = out[:-1, :-1], out[1:, 1:], out[:-1, 1:], out[1:, :-1]
    assert not np.any(a & c & ~d & ~e) and not np.any(d & e & ~a & ~c)
    assert np.all(out[blocked])  # only free cells change


def test_close_pinches_blocks_exactly_one_cell_of_a_lone_pinch() -> None:
    blocked = np.zeros((4, 4), dtype=bool)
    blocked[1, 1] = blocked[2, 2] = True
    out = close_pinches(blocked)
    assert int(out.sum()) == 3 and (out[1, 2] or out[2, 1])
    for spared, closed in (((1, 2), (2, 1)), ((2, 1), (1, 2))):  # a kept cell (an access
        keep = np.zeros_like(blocked)  # point) stays free, the other cell closes the pinch
        keep[spared] = True
        out = close_pinches(blocked, keep)
        assert not out[spared] and out[closed]


def _field_to(goal: tuple[float, float], blocked: np.ndarray) -> np.ndarray:
    from heatfleet.planning.fields import distance_field
    from heatfleet.planning.goals import point_goal

    cost = np.where(blocked, np.inf, 1.0)
    return distance_field(cost, point_goal(GRID, cost, *goal))


def test_best_heading_points_at_the_goal_in_open_space() -> None:
    blocked = np.zeros(GRID.shape, dtype=bool)
    field = _field_to((10.5, 6.5), blocked)
    assert best_heading(GRID, blocked, field, 2.5, 6.5, Stride(1.0, 0.25, (10.5, 6.5), 0.5)) == 0
    field = _field_to((2.5, 10.5), blocked)
    assert best_heading(GRID, blocked, field, 2.5, 2.5, Stride(1.0, 0.25, (2.5, 10.5), 0.5)) == 9
    # next to the goal the heading that reaches it wins
    assert best_heading(GRID, blocked, field, 2.5, 9.8, Stride(1.0, 0.25, (2.5, 10.5), 0.5)) == 9


@pytest.mark.parametrize("seed", range(8))
def test_best_heading_is_the_lowest_unrefused_move(seed: int) -> None:
    """Against :func:`move` heading by heading: no move that :func:`move` makes without a
    bump ends lower than the chosen heading's."""
    from heatfleet.lattice import sample

    blocked = _free_map(seed, 0.2)
    free = np.argwhere(~blocked)
    rng = np.random.default_rng(seed)
    gj, gi = free[rng.integers(len(free))]
    goal = (gi + 0.5, gj + 0.5)
    field = _field_to(goal, blocked)
    for _ in range(20):
        j, i = free[rng.integers(len(free))]
        x, y = i + rng.random(), j + rng.random()
        if not np.isfinite(sample(field, GRID, np.array(x), np.array(y))):
            continue
        k = best_heading(GRID, blocked, field, x, y, Stride(1.0, 0.25, goal, 0.5))
        moves = [
            move(GRID, blocked, x, y, h, Stride(1.0, 0.25, goal, 0.5)) for h in range(N_HEADINGS)
        ]
        if any(m.reached for m in moves):
            assert k is not None and moves[k].reached
            continue
        clean = [
            float(sample(field, GRID, np.array(m.x), np.array(m.y))) for m in moves if not m.bumped
        ]
        chosen = moves[k] if k is not None else None
        if clean and chosen is not None and not chosen.bumped:
            assert (
                float(sample(field, GRID, np.array(chosen.x), np.array(chosen.y)))
                <= min(clean) + 1e-9
            )


@pytest.mark.parametrize("seed", range(6))
def test_best_heading_reads_the_field_only_within_its_reach(seed: int) -> None:
    """Every node outside :func:`look_ahead_reach`'s box made unreachable or scrambled, the
    heading stays the same: what lets the replanners settle their fields only there."""
    from heatfleet.planning.fields import nodes_around

    rng = np.random.default_rng(seed)
    blocked = _free_map(seed, 0.15)
    free = np.argwhere(~blocked)
    gj, gi = free[rng.integers(len(free))]
    goal = (gi + 0.5, gj + 0.5)
    field = _field_to(goal, blocked)
    for dist, sub in ((1.0, 0.25), (1.3, 0.5), (0.7, 0.2)):
        stride = Stride(dist, sub, goal, 0.5)
        for _ in range(25):
            j, i = free[rng.integers(len(free))]
            # points on cell edges too, where the box is tightest
            x, y = i + rng.choice([0.0, rng.random()]), j + rng.choice([0.0, rng.random()])
            near = nodes_around(GRID, x, y, look_ahead_reach(dist))
            want = best_heading(GRID, blocked, field, x, y, stride)
            for outside in (np.inf, rng.random(field.shape) * 30):
                cut = np.where(near, field, outside)
                assert best_heading(GRID, blocked, cut, x, y, stride) == want
