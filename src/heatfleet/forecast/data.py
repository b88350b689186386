"""Forecasting datasets over recorded runs: split by run and by layout, batches of one layout.

A :class:`LayoutSet` holds one layout's windows per split, its contextual features and its
node set. On a layout seen in training the nodes are the cells some training run occupied
(STAR omits the others, §4.3.1); on a held-out layout, which has no training history,
they are the cells a body can touch (:func:`~heatfleet.forecast.features.reachable_cells`).
Batches never mix layouts, because each layout has its own grid and graph.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import lightning as L
import numpy as np
import torch
from numpy.typing import NDArray
from torch.utils.data import DataLoader, Dataset, Sampler

from heatfleet.errors import HeatmapFormatError, InputError
from heatfleet.forecast.features import context_features, reachable_cells
from heatfleet.forecast.graph import GridGraph, grid_graph
from heatfleet.forecast.models import LayoutTensors
from heatfleet.forecast.windows import Windows
from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import CellObjects
from heatfleet.heatmap.runs import RecordedRun
from heatfleet.split import Split


@dataclass(frozen=True)
class SplitRule:
    """The forecaster's view of the split: roles as :class:`~heatfleet.split.Split` gives them,
    restricted to some worker counts.

    ``prep`` runs (held-out layouts' runs of non-test seeds) are no forecasting data: no model
    trains or validates on a held-out layout, and its test runs are its test seeds' only.

    Attributes:
        split: the pipeline's split.
        workers: keep only runs with these worker counts (None: all).
    """

    split: Split
    workers: tuple[int, ...] | None = None

    def assign(self, run: RecordedRun) -> str | None:
        """``train``, ``val``, ``test`` or None (filtered out)."""
        if self.workers is not None and run.n_workers not in self.workers:
            return None
        role = self.split.role(run)
        return None if role == "prep" else role


@dataclass
class LayoutSet:
    """One layout's data for forecasting.

    Attributes:
        key: layout id.
        grid: its grid.
        seen: whether it has training runs.
        context: ``[C, F]`` contextual features.
        graph: the node set and edges (see the module docstring).
        windows: windows per split (absent when the split has no run of this layout).
        runs: run infos per split.
        out_of_range: its test runs are ``sim.out_of_range``'s, whose behaviour lies outside
            the training ranges (its ``train`` windows, when present, are the seen layout's,
            for the occupancy prior only).
    """

    key: str
    grid: GridSpec
    seen: bool
    context: NDArray[np.float32]
    graph: GridGraph
    windows: dict[str, Windows] = field(default_factory=dict)
    runs: dict[str, list[RecordedRun]] = field(default_factory=dict)
    out_of_range: bool = False

    def tensors(self) -> LayoutTensors:
        """The layout as model input."""
        return LayoutTensors.build(self.key, self.graph, self.context)


def build_layout_sets(
    runs: Sequence[RecordedRun],
    rule: SplitRule,
    layouts_dir: str | Path,
    features: Sequence[str],
    q: int,
    p: int,
    strides: dict[str, int],
    cache_dir: str | Path | None = None,
) -> list[LayoutSet]:
    """Split ``runs`` by ``rule`` and build one :class:`LayoutSet` per layout that has any.

    ``layouts_dir/<layout>/`` must hold ``objects.parquet`` and ``walkable.npy`` (stage
    ``sim_configs``). ``strides`` gives the window stride per split.

    Raises:
        HeatmapFormatError: a run on another grid than its layout's other runs, or too short.
        InputError: naming a layout file that is missing.
    """
    by_layout: dict[str, dict[str, list[RecordedRun]]] = {}
    for run in runs:
        split = rule.assign(run)
        if split is not None:
            by_layout.setdefault(run.layout_id, {}).setdefault(split, []).append(run)
    out = []
    for key in sorted(by_layout):
        split_runs = by_layout[key]
        windows = _windows(key, split_runs, q, p, strides, cache_dir)
        out.append(_layout_set(key, Path(layouts_dir) / key, features, windows, split_runs))
    return out


def _windows(
    key: str,
    split_runs: dict[str, list[RecordedRun]],
    q: int,
    p: int,
    strides: dict[str, int],
    cache_dir: str | Path | None,
) -> dict[str, Windows]:
    """The windows of a layout's runs per split, all on one grid."""
    windows = {
        s: Windows.from_runs([r.path for r in rs], q, p, strides.get(s, 1), cache_dir)
        for s, rs in split_runs.items()
    }
    grid = next(iter(windows.values())).grid
    for s, w in windows.items():
        if w.grid != grid:
            raise HeatmapFormatError(
                split_runs[s][0].path, f"grid {w.grid} differs from {grid} of layout {key}"
            )
    return windows


def _layout_set(
    key: str,
    folder: Path,
    features: Sequence[str],
    windows: dict[str, Windows],
    split_runs: dict[str, list[RecordedRun]],
) -> LayoutSet:
    """A layout's set: its context features and graph (the cells its training runs ever
    occupied, or, on a layout without training runs, every reachable cell)."""
    from heatfleet.heatmap.parquet import OBJECTS_FILE, WALKABLE_FILE, read_objects

    for name in (OBJECTS_FILE, WALKABLE_FILE):
        if not (folder / name).is_file():
            raise InputError(folder / name, f"missing: layout {key!r} needs it (stage sim_configs)")
    grid = next(iter(windows.values())).grid
    objects: CellObjects = read_objects(folder / OBJECTS_FILE)
    seen = "train" in windows
    if seen:
        keep = ~windows["train"].never_occupied().reshape(grid.shape)
    else:
        keep = reachable_cells(np.load(folder / WALKABLE_FILE))
    context = context_features(objects, grid.n_cells, features)
    return LayoutSet(key, grid, seen, context, grid_graph(keep), windows, split_runs)


class WindowDataset(Dataset):
    """Windows of one split over several layouts; an item is ``(layout index, window row)``.

    ``every`` keeps every n-th window of each layout (a cheaper epoch for a costly model).
    """

    def __init__(
        self, layouts: Sequence[LayoutSet], split: str, target: str = "occupancy", every: int = 1
    ) -> None:
        if target not in ("occupancy", "counts"):
            raise ValueError(f"target must be occupancy or counts, got {target!r}")
        self.layouts, self.split, self.target = list(layouts), split, target
        self.items = np.array(
            [
                (i, row)
                for i, ls in enumerate(self.layouts)
                if split in ls.windows
                for row in range(0, len(ls.windows[split]), every)
            ],
            dtype=np.int64,
        ).reshape(-1, 2)

    def __len__(self) -> int:
        return int(self.items.shape[0])

    def __getitem__(self, k: int) -> tuple[int, NDArray[np.uint8], NDArray[np.uint8]]:
        i, row = self.items[k]
        hist, targ = self.layouts[i].windows[self.split].batch(np.array([row]))
        return int(i), hist[0], targ[0]

    def collate(self, items: list[tuple[int, NDArray[np.uint8], NDArray[np.uint8]]]) -> dict:
        """``{"layout": i, "history": [B, Q, C] occupancy, "target": [B, P, C]}`` (float32)."""
        layout = {i for i, _, _ in items}
        if len(layout) != 1:
            raise ValueError("a batch mixes layouts; use LayoutBatchSampler")
        hist = torch.from_numpy(np.stack([h for _, h, _ in items]))
        targ = torch.from_numpy(np.stack([t for _, _, t in items]))
        target = (targ > 0).float() if self.target == "occupancy" else targ.float()
        return {"layout": layout.pop(), "history": (hist > 0).float(), "target": target}


class LayoutBatchSampler(Sampler[list[int]]):
    """Batches whose windows all come from one layout; shuffled per epoch when ``shuffle``."""

    def __init__(self, dataset: WindowDataset, batch_size: int, shuffle: bool, seed: int = 0):
        self.dataset, self.batch_size, self.shuffle, self.seed = dataset, batch_size, shuffle, seed
        self.epoch = 0

    def _batches(self) -> list[list[int]]:
        rng = np.random.default_rng((self.seed, self.epoch))
        layout = self.dataset.items[:, 0]
        batches = []
        for i in np.unique(layout):
            idx = np.flatnonzero(layout == i)
            if self.shuffle:
                idx = rng.permutation(idx)
            batches += [
                idx[k : k + self.batch_size].tolist() for k in range(0, idx.size, self.batch_size)
            ]
        if self.shuffle:
            batches = [batches[k] for k in rng.permutation(len(batches))]
        return batches

    def __iter__(self) -> Iterator[list[int]]:
        batches = self._batches()
        self.epoch += 1
        return iter(batches)

    def __len__(self) -> int:
        layout = self.dataset.items[:, 0]
        return sum(
            -(-int(np.count_nonzero(layout == i)) // self.batch_size) for i in np.unique(layout)
        )


class ForecastDataModule(L.LightningDataModule):
    """Lightning data module over :class:`LayoutSet` objects (train, val and test loaders)."""

    def __init__(
        self,
        layouts: Sequence[LayoutSet],
        batch_size: int = 32,
        seed: int = 0,
        target: str = "occupancy",
        every: int = 1,
    ) -> None:
        super().__init__()
        self.layouts, self.batch_size, self.seed, self.target = (
            list(layouts),
            batch_size,
            seed,
            target,
        )
        self.every = every

    def loader(self, split: str, shuffle: bool) -> DataLoader:
        """A loader of one split's windows (training windows thinned by ``every``)."""
        ds = WindowDataset(self.layouts, split, self.target, self.every if split == "train" else 1)
        if len(ds) == 0:
            raise ValueError(f"no {split} windows in layouts {[ls.key for ls in self.layouts]}")
        sampler = LayoutBatchSampler(ds, self.batch_size, shuffle, self.seed)
        return DataLoader(ds, batch_sampler=sampler, collate_fn=ds.collate)

    def train_dataloader(self) -> DataLoader:
        return self.loader("train", shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self.loader("val", shuffle=False)

    def test_dataloader(self) -> DataLoader:
        return self.loader("test", shuffle=False)

    def has(self, split: str) -> bool:
        """Whether any layout has windows of ``split``."""
        return any(split in ls.windows for ls in self.layouts)
