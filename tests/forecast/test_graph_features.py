"""Grid → graph (STAR Figure 19 and its edge count), contextual features, exact coarsening."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from heatfleet.errors import HeatmapFormatError
from heatfleet.forecast.features import (
    check_features,
    coarsen_occupancy,
    context_features,
    reachable_cells,
)
from heatfleet.forecast.graph import SELF_LOOP, grid_graph
from heatfleet.grid import GridSpec, count_disks
from heatfleet.heatmap.frame import CellObject, CellObjects


def test_full_grid_has_the_seeds_edge_count() -> None:
    # STAR §4.3.1: "without omitting these nodes, the graph would have 10000 nodes with
    # 88,804 edges"
    g = grid_graph(np.ones((100, 100), dtype=bool))
    assert g.n_nodes == 10_000 and g.n_edges == 88_804


def test_three_by_three_with_an_omitted_cell() -> None:
    keep = np.ones((3, 3), dtype=bool)
    assert grid_graph(keep).n_edges == 4 * 4 + 4 * 6 + 9  # corners, sides, centre (+ self)
    keep[1, 1] = False  # the centre never occupied: it and its 16 edges go
    g = grid_graph(keep)
    assert g.n_nodes == 8 and g.n_edges == 49 - 9 - 8
    assert not g.node_mask()[4] and g.cells.tolist() == [0, 1, 2, 3, 5, 6, 7, 8]


def test_edges_are_bidirectional_and_directions_match_offsets() -> None:
    rng = np.random.default_rng(0)
    keep = rng.random((7, 9)) < 0.6
    g = grid_graph(keep)
    pairs = set(map(tuple, g.edge_index.T.tolist()))
    assert all((d, s) in pairs for s, d in pairs)
    s_cell, d_cell = g.cells[g.edge_index[0]], g.cells[g.edge_index[1]]
    sj, si = np.divmod(s_cell, 9)
    dj, di = np.divmod(d_cell, 9)
    assert np.array_equal(g.direction, 3 * (dj - sj + 1) + (di - si + 1))
    assert np.count_nonzero(g.direction == SELF_LOOP) == g.n_nodes
    assert np.abs(dj - sj).max() <= 1 and np.abs(di - si).max() <= 1
    with pytest.raises(ValueError, match="empty"):
        grid_graph(np.zeros((2, 2), dtype=bool))


def test_context_features_and_reachable_cells() -> None:
    objects = CellObjects(
        6,
        (
            CellObject(0, "w", "wall"),
            CellObject(2, "s", "station", 1),
            CellObject(2, "c", "coffee"),
            CellObject(5, "g", "gate"),
        ),
    )
    ctx = context_features(objects, 6, ["workbench", "wall"])
    assert ctx.tolist() == [[1, 0], [0, 0], [0, 1], [0, 0], [0, 0], [0, 0]]  # wall, workbench
    assert context_features(None, 6, ["coffee"]).sum() == 0
    with pytest.raises(ValueError, match="unknown contextual"):
        check_features(["forklift"])
    walk = np.zeros((4, 5), dtype=bool)
    walk[0, 0] = True
    reach = reachable_cells(walk)
    assert np.flatnonzero(reach.ravel()).tolist() == [0, 1, 5, 6]


@settings(max_examples=30, deadline=None)
@given(
    xs=st.lists(st.floats(0.3, 7.7), min_size=1, max_size=6),
    ys=st.lists(st.floats(0.3, 5.7), min_size=6, max_size=6),
)
def test_coarsened_occupancy_equals_rasterising_at_the_coarse_size(xs: list, ys: list) -> None:
    fine = GridSpec(0.0, 0.0, 0.5, 16, 12)
    coarse_grid = GridSpec(0.0, 0.0, 1.0, 8, 6)
    y = ys[: len(xs)]
    frames = count_disks(fine, xs, y, 0.3).reshape(1, -1)
    grid, occ = coarsen_occupancy(fine, frames, 1.0)
    assert grid == coarse_grid
    expected = count_disks(coarse_grid, xs, y, 0.3).reshape(1, -1) > 0
    assert np.array_equal(occ.astype(bool), expected)


def test_coarsening_needs_an_integer_ratio() -> None:
    with pytest.raises(HeatmapFormatError, match="integer ratio"):
        coarsen_occupancy(GridSpec(0, 0, 0.5, 4, 4), np.zeros((1, 16)), 0.75, "x.parquet")
