"""GridSpec and exact rasterisation, against hand cases and a brute-force shapely overlap."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from heatfleet.grid import GridError, GridSpec, box_cells, box_corners, count_disks, disk_cells

GRID = GridSpec(x0=-2.0, y0=-1.5, cell=0.8, nx=9, ny=7)


def cell_square(grid: GridSpec, i: int, j: int) -> shapely.Polygon:
    """Cell (i, j) as a shapely square."""
    x0, y0 = grid.x0 + i * grid.cell, grid.y0 + j * grid.cell
    return shapely.box(x0, y0, x0 + grid.cell, y0 + grid.cell)


def brute_disk(grid: GridSpec, x: float, y: float, r: float) -> tuple[set[int], float]:
    """Cells whose square meets the disk's interior, and the smallest |distance - r| margin."""
    cells, margin = set(), math.inf
    for j in range(grid.ny):
        for i in range(grid.nx):
            sq = cell_square(grid, i, j)
            d = sq.distance(shapely.Point(x, y))
            margin = min(margin, abs(d - r))
            if d < r:
                cells.add(j * grid.nx + i)
    return cells, margin


def brute_box(grid: GridSpec, corners: np.ndarray) -> tuple[set[int], float]:
    """Cells with positive-area intersection; the smallest non-zero area seen, for filtering."""
    poly = shapely.Polygon(corners)
    cells, smallest = set(), math.inf
    for j in range(grid.ny):
        for i in range(grid.nx):
            sq = cell_square(grid, i, j)
            area = sq.intersection(poly).area
            dist = sq.distance(poly)
            if area > 0:
                smallest = min(smallest, area)
                cells.add(j * grid.nx + i)
            elif dist == 0:
                smallest = min(smallest, 0.0)  # touching: a degenerate case, tested by hand
    return cells, smallest


def test_flat_index_is_row_major_from_bottom_left() -> None:
    g = GridSpec(0, 0, 1, 5, 5)
    assert g.flat(0, 0) == 0
    assert g.flat(4, 4) == 24
    assert g.flat(1, 2) == 11
    i, j = g.unflat(np.array([0, 11, 24]))
    assert i.tolist() == [0, 1, 4] and j.tolist() == [0, 2, 4]
    assert g.shape == (5, 5)


def test_cell_of_uses_half_open_cells() -> None:
    g = GridSpec(x0=-2.0, y0=-1.5, cell=0.5, nx=9, ny=7)
    i, j = g.cell_of([-2.0, -1.5, -1.5 - 1e-12, 2.5], [-1.5, -1.5, -1.0, 2.0])
    assert i.tolist() == [0, 1, 0, 9]
    assert j.tolist() == [0, 0, 1, 7]
    assert g.contains(i, j).tolist() == [True, True, True, False]


def test_gridspec_rejects_bad_values_with_the_key() -> None:
    with pytest.raises(GridError, match=r"grid.cell must be > 0, got -1"):
        GridSpec(0, 0, -1, 3, 3)
    with pytest.raises(GridError, match="grid.nx"):
        GridSpec(0, 0, 1, 0, 3)
    with pytest.raises(GridError, match="grid.x0"):
        GridSpec(float("nan"), 0, 1, 3, 3)
    with pytest.raises(GridError, match="lacks cell"):
        GridSpec.from_dict({"x0": 0, "y0": 0, "nx": 1, "ny": 1})


def test_cell_centers_lie_in_their_cells() -> None:
    xs, ys = GRID.cell_centers()
    assert xs.shape == ys.shape == GRID.shape
    i, j = GRID.cell_of(xs, ys)
    assert np.array_equal(GRID.flat(i, j).reshape(-1), np.arange(GRID.n_cells))
    assert xs[0, 0] == pytest.approx(-1.6) and ys[0, 0] == pytest.approx(-1.1)


def test_covering_aligns_to_cell_multiples() -> None:
    g = GridSpec.covering(-0.3, 0.2, 3.1, 2.0, 0.5)
    assert (g.x0, g.y0, g.nx, g.ny) == (-0.5, 0.0, 8, 4)
    assert g.x1 >= 3.1 and g.y1 >= 2.0
    assert GridSpec.from_dict(g.to_dict()) == g


def test_disk_centred_on_a_corner_counts_in_four_cells() -> None:
    g = GridSpec(0, 0, 1, 5, 5)
    _, cells = disk_cells(g, [2.0], [3.0], 0.3)
    assert cells.tolist() == [g.flat(1, 2), g.flat(2, 2), g.flat(1, 3), g.flat(2, 3)]


def test_disk_touching_an_edge_does_not_count_there() -> None:
    g = GridSpec(0, 0, 1, 5, 5)
    _, cells = disk_cells(g, [0.7], [0.5], 0.3)  # rim touches x = 1 at one point
    assert cells.tolist() == [0]
    _, cells = disk_cells(g, [0.70001], [0.5], 0.3)
    assert cells.tolist() == [0, 1]


def test_disk_near_a_corner_misses_the_diagonal_cell() -> None:
    g = GridSpec(0, 0, 1, 5, 5)
    # 0.25 from both edges near corner (1, 1): the corner is 0.354 away > r = 0.3
    _, cells = disk_cells(g, [0.75], [0.75], 0.3)
    assert cells.tolist() == [0, 1, 5]
    # r = 0.36 reaches the corner: all four cells
    _, cells = disk_cells(g, [0.75], [0.75], 0.36)
    assert cells.tolist() == [0, 1, 5, 6]


def test_disks_are_clipped_at_the_grid_border() -> None:
    g = GridSpec(0, 0, 1, 3, 3)
    counts = count_disks(g, [0.0, 3.7, 10.0], [0.0, 1.5, 10.0], 0.6)
    assert counts.sum() == 1  # first disk: only cell (0,0) is inside the grid; others outside
    assert counts[0, 0] == 1
    counts = count_disks(g, [3.5], [1.5], 0.6)  # reaches x = 2.9, inside column 2
    assert counts.reshape(-1).nonzero()[0].tolist() == [g.flat(2, 1)]


def test_big_disk_spans_many_cells() -> None:
    g = GridSpec(0, 0, 0.5, 20, 20)
    _, cells = disk_cells(g, [5.0], [5.0], 2.0)
    expected, _ = brute_disk(g, 5.0, 5.0, 2.0)
    assert set(cells.tolist()) == expected


def test_count_disks_matches_the_star_toy_example() -> None:
    """STAR Figure 4/5: one human in cells 10, 11, 15 and two in cell 16 (5x5, 0.8 m)."""
    g = GridSpec(0, 0, 0.8, 5, 5)
    # One human over the corner shared by cells 10, 11, 15, 16; another inside cell 16 only.
    counts = count_disks(g, [0.8, 1.2], [2.3, 2.8], 0.3).reshape(-1)
    assert {k: int(v) for k, v in enumerate(counts) if v} == {10: 1, 11: 1, 15: 1, 16: 2}


def test_disk_cells_is_vectorised_and_sorted() -> None:
    rng = np.random.default_rng(0)
    x = rng.uniform(GRID.x0, GRID.x1, 2000)
    y = rng.uniform(GRID.y0, GRID.y1, 2000)
    d, c = disk_cells(GRID, x, y, 0.3)
    assert np.all(np.diff(d) >= 0)
    for k in (0, 17, 1999):
        assert set(c[d == k].tolist()) == brute_disk(GRID, x[k], y[k], 0.3)[0]


def test_disk_cells_rejects_bad_input() -> None:
    with pytest.raises(GridError, match="NaN"):
        disk_cells(GRID, [float("nan")], [0.0], 0.3)
    with pytest.raises(GridError, match="radius must be > 0"):
        disk_cells(GRID, [0.0], [0.0], 0.0)
    with pytest.raises(GridError, match="differ in shape"):
        disk_cells(GRID, [0.0, 1.0], [0.0], 0.3)
    d, c = disk_cells(GRID, [], [], 0.3)
    assert d.size == 0 and c.size == 0


@settings(max_examples=300, deadline=None)
@given(
    x=st.floats(-3.0, 6.0),
    y=st.floats(-2.5, 5.0),
    r=st.floats(0.05, 2.0),
)
def test_disk_cells_equal_brute_force(x: float, y: float, r: float) -> None:
    expected, margin = brute_disk(GRID, x, y, r)
    assume(margin > 1e-9)  # exact tangency is covered by the hand cases above
    _, cells = disk_cells(GRID, [x], [y], r)
    assert set(cells.tolist()) == expected


def test_axis_aligned_box_covers_exactly_its_cells() -> None:
    g = GridSpec(0, 0, 1, 10, 10)
    # 2 x 1 box from x 3..5, y 4..5: edges on cell lines, so exactly cells (3,4) and (4,4)
    assert box_cells(g, 4.0, 4.5, 2.0, 1.0, 0.0).tolist() == [g.flat(3, 4), g.flat(4, 4)]
    # the same box turned by 90 degrees: x 3.5..4.5, y 3.5..5.5
    got = box_cells(g, 4.0, 4.5, 2.0, 1.0, 90.0).tolist()
    assert got == sorted(g.flat(i, j) for i in (3, 4) for j in (3, 4, 5))
    # 180 and -180 degrees give the original footprint
    assert box_cells(g, 4.0, 4.5, 2.0, 1.0, 180.0).tolist() == [g.flat(3, 4), g.flat(4, 4)]
    assert box_cells(g, 4.0, 4.5, 2.0, 1.0, -180.0).tolist() == [g.flat(3, 4), g.flat(4, 4)]


def test_box_outside_the_grid_has_no_cells() -> None:
    g = GridSpec(0, 0, 1, 4, 4)
    assert box_cells(g, 10.0, 10.0, 1.0, 1.0, 30.0).size == 0


def test_diamond_skips_the_corner_cells() -> None:
    g = GridSpec(0, 0, 1, 6, 6)
    # A square of side 2 turned 45 degrees about (3, 3): its tips reach 3 +- 1.414
    got = set(box_cells(g, 3.0, 3.0, 2.0, 2.0, 45.0).tolist())
    expected, _ = brute_box(g, box_corners(3.0, 3.0, 2.0, 2.0, 45.0))
    assert got == expected
    assert g.flat(1, 1) not in got  # the tip passes (1.59, 3) but not the corner cell (1, 1)


def test_box_rejects_bad_sizes() -> None:
    with pytest.raises(GridError, match="sides must be > 0"):
        box_cells(GRID, 0, 0, 0.0, 1.0, 0.0)
    with pytest.raises(GridError, match="yaw_deg must be finite"):
        box_cells(GRID, 0, 0, 1.0, 1.0, float("inf"))


@settings(max_examples=300, deadline=None)
@given(
    cx=st.floats(-3.0, 6.0),
    cy=st.floats(-2.5, 5.0),
    sx=st.floats(0.05, 5.0),
    sy=st.floats(0.05, 5.0),
    yaw=st.floats(-360.0, 360.0),
)
def test_box_cells_equal_brute_force(
    cx: float, cy: float, sx: float, sy: float, yaw: float
) -> None:
    corners = box_corners(cx, cy, sx, sy, yaw)
    expected, smallest = brute_box(GRID, corners)
    assume(smallest > 1e-6)  # skip (near-)touching, covered by the hand cases
    assert set(box_cells(GRID, cx, cy, sx, sy, yaw).tolist()) == expected


def test_box_edges_on_cell_lines_survive_rounding() -> None:
    g = GridSpec(-5.0, -5.0, 0.1, 100, 100)
    # 0.3 m wide box from x = 0.1 to 0.4: centre 0.25 is not exact in binary
    cells = box_cells(g, 0.1 + 0.3 / 2, 0.05, 0.3, 0.1, 0.0)
    i, j = g.unflat(cells)
    assert sorted(i.tolist()) == [51, 52, 53] and set(j.tolist()) == {50}
