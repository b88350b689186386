"""The stage's cell subgroups: places of the layout folder and density, on the node cells."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from heatfleet.forecast.data import build_layout_sets
from heatfleet.forecast.groups import cell_groups, grouping
from heatfleet.forecast.places import DENSITIES, PLACES, density_masks, place_masks
from heatfleet.heatmap.parquet import read_objects
from heatfleet.heatmap.runs import find_runs
from tests.forecast.test_data import make_world, rule_of


def test_cell_groups_are_places_and_density_on_the_node_cells(tmp_path: Path) -> None:
    world = make_world(tmp_path)
    sets = build_layout_sets(
        find_runs(world / "sim"), rule_of(("b",)), world / "layouts", [], 3, 4, {}
    )
    seen, held = sets
    of = cell_groups(world / "layouts", "a")
    last = np.random.default_rng(0).random((3, seen.grid.n_cells)) < 0.3
    assert of(seen, "a", last) == {}  # the all-worker group is not split
    masks = of(seen, "a/n010", last)
    assert sorted(masks) == sorted((*PLACES, *DENSITIES))
    folder = world / "layouts" / "a"
    places = place_masks(
        np.load(folder / "walkable.npy"), read_objects(folder / "objects.parquet"), 1.0
    )
    dens = density_masks(last, seen.grid.shape, 1.0)
    for k in PLACES:
        assert masks[k].shape == (3, seen.graph.n_nodes)
        assert np.array_equal(masks[k][1], places[k].ravel()[seen.graph.cells])
    for k in DENSITIES:
        assert np.array_equal(masks[k], dens[k][:, seen.graph.cells])
    assert sorted(of(held, "held_out", last)) == sorted(masks)
    assert sorted(of(held, "real", last)) == sorted(DENSITIES)  # no layout: density only
    assert grouping("a")(seen, 10) == ["a", "a/n010"] and grouping("a")(held, 5) == ["held_out"]
