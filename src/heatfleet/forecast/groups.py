"""The evaluation groups of the forecaster stage: windows by test set and worker count, and
within them cells by place (near stations, doors, aisle crossings) and by local density."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from heatfleet.forecast.data import LayoutSet
from heatfleet.forecast.evaluate import CellGroupsOf
from heatfleet.forecast.places import density_masks, place_masks
from heatfleet.heatmap.frame import REAL_LAYOUT_PREFIX
from heatfleet.heatmap.parquet import OBJECTS_FILE, WALKABLE_FILE, read_objects

OUT_OF_RANGE = "out_of_range"
"""The test set and group of the runs whose behaviour lies outside the training ranges."""


def grouping(graph_layout: str) -> Callable[[LayoutSet, int], list[str]]:
    """The groups a window counts in (:data:`~heatfleet.forecast.evaluate.GroupOf`): the graph
    layout (also by worker count), held-out layouts, real scenes (also each scene), runs of
    out-of-range behaviour (also by worker count)."""

    def group_of(ls: LayoutSet, n_workers: int) -> list[str]:
        if ls.key.startswith(REAL_LAYOUT_PREFIX):
            return ["real", ls.key]
        if ls.out_of_range:
            return [OUT_OF_RANGE, f"{OUT_OF_RANGE}/n{n_workers:03d}"]
        if not ls.seen:
            return ["held_out"]
        return [graph_layout, f"{graph_layout}/n{n_workers:03d}"]

    return group_of


def test_set(ls: LayoutSet, graph_layout: str) -> str | None:
    """The test set of ``forecast.evaluate`` a layout belongs to: ``graph``, ``held_out``,
    ``real``, ``out_of_range`` (None: another seen layout, not evaluated)."""
    if ls.key.startswith(REAL_LAYOUT_PREFIX):
        return "real"
    if ls.out_of_range:
        return OUT_OF_RANGE
    if not ls.seen:
        return "held_out"
    return "graph" if ls.key == graph_layout else None


def cell_groups(layouts_dir: Path, graph_layout: str) -> CellGroupsOf:
    """The cell subgroups (:data:`~heatfleet.forecast.evaluate.CellGroupsOf`) of the graph
    layout's per-worker-count groups and of the held-out layouts: the places of
    :func:`~heatfleet.forecast.places.place_masks` (from ``layouts_dir/<layout>/``) and the
    density bins of :func:`~heatfleet.forecast.places.density_masks`; real scenes, which have
    no layout, by density only."""
    places: dict[str, dict[str, NDArray[np.bool_]]] = {}

    def of(ls: LayoutSet, group: str, last: NDArray[np.bool_]) -> dict[str, NDArray[np.bool_]]:
        if group not in ("held_out", "real") and not group.startswith(f"{graph_layout}/n"):
            return {}
        out = {
            k: m[:, ls.graph.cells]
            for k, m in density_masks(last, ls.grid.shape, ls.grid.cell).items()
        }
        if group == "real":
            return out
        if ls.key not in places:
            folder = layouts_dir / ls.key
            walkable = np.load(folder / WALKABLE_FILE)
            masks = place_masks(walkable, read_objects(folder / OBJECTS_FILE), ls.grid.cell)
            places[ls.key] = {k: m.ravel()[ls.graph.cells] for k, m in masks.items()}
        n = last.shape[0]
        return {**{k: np.broadcast_to(m, (n, m.size)) for k, m in places[ls.key].items()}, **out}

    return of
