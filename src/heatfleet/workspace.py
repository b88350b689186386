"""Where the pipeline's files live: :class:`Workspace` names every folder the stages write and
read, under the four roots of ``paths`` (``data``, ``models``, ``reports``, ``external``).

Stages, the command line and the loaders take their paths from here instead of joining folder
names by hand, so the layout below is spelt once::

    data/samples/<name>.png                       samples
    data/pictures/wfc_<k>.png, wfc_<k>.json       layouts
    data/layouts/<layout>/                        sim_configs
    data/workers/profiles.yaml                    workers
    data/heatmaps/sim/<layout>/<run>/             simulate
    data/heatmaps/real/<scene>/                   detections
    data/average/<layout>/average.parquet         average
    data/costmaps/<layout>/                       costmaps
    data/heatmaps/fleet/<layout>/<run>/           fleet_runs
    models/forecaster/<name>.pt                   forecaster
    models/rl/policy.pt, spec.json                rl
    reports/<stage>/ (forecaster: reports/forecast/), figures in reports/<stage>/figures/
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from heatfleet.config import HeatfleetConfig

REPORT_FOLDERS = {"forecaster": "forecast"}
"""Stages whose reports folder is not named after the stage (``reports/forecast/``)."""


def report_folder(stage: str) -> str:
    """The folder under ``paths.reports`` where ``stage`` writes ``metrics.json``."""
    return REPORT_FOLDERS.get(stage, stage)


def run_name(n_workers: int, seed: int) -> str:
    """A simulated run's folder name, ``n<workers>_s<seed>`` (``n100_s02``), under its layout's
    folder (:meth:`Workspace.sim_run`, :attr:`Workspace.fleet_heatmaps`)."""
    return f"n{n_workers:03d}_s{seed:02d}"


@dataclass(frozen=True)
class Workspace:
    """The roots of a pipeline's files and every folder the stages derive from them."""

    data: Path
    models: Path
    reports: Path
    external: Path

    @classmethod
    def of(cls, cfg: HeatfleetConfig, root: Path) -> Workspace:
        """The roots ``paths`` names, relative to the repository root ``root`` (absolute ones,
        as a sweep job's, are kept)."""
        p = cfg.paths
        return cls(root / p.data, root / p.models, root / p.reports, root / p.external)

    @classmethod
    def from_data(cls, data: Path, models: Path | None = None) -> Workspace:
        """The workspace around a data folder, for the command line and the loaders that are
        given one: ``models`` (default ``models/`` beside ``data``), ``reports/`` beside it
        and ``external/`` inside it, as the default ``paths`` place them."""
        data = Path(data)
        return cls(
            data,
            data.parent / "models" if models is None else Path(models),
            data.parent / "reports",
            data / "external",
        )

    @property
    def samples(self) -> Path:
        """``data/samples/``: the WFC sample pictures, ``<name>.png`` (one pixel per tile)."""
        return self.data / "samples"

    @property
    def pictures(self) -> Path:
        """``data/pictures/``: accepted layout pictures ``wfc_<k>.png`` with their
        ``wfc_<k>.json`` summaries."""
        return self.data / "pictures"

    @property
    def layouts(self) -> Path:
        """``data/layouts/``: the simulation config of every layout, one folder each."""
        return self.data / "layouts"

    def layout(self, key: str) -> Path:
        """``data/layouts/<layout>/``: ``objects.xml``, ``objects.parquet``, ``walkable.npy``,
        ``grid.json``, ``picture.png`` and ``stations.json`` of one layout."""
        return self.layouts / key

    @property
    def worker_profiles(self) -> Path:
        """``data/workers/profiles.yaml``: the worker-behaviour profiles the simulator reads."""
        return self.data / "workers" / "profiles.yaml"

    @property
    def sim_heatmaps(self) -> Path:
        """``data/heatmaps/sim/``: the simulated runs, ``<layout>/<run>/``, with each layout's
        ``objects.parquet`` in ``<layout>/``."""
        return self.data / "heatmaps" / "sim"

    def sim_run(self, layout: str, run: str) -> Path:
        """``data/heatmaps/sim/<layout>/<run>/``: one simulated run (``heatmaps.parquet``,
        ``usage.parquet``, optionally ``trajectories.parquet``)."""
        return self.sim_heatmaps / layout / run

    @property
    def real_heatmaps(self) -> Path:
        """``data/heatmaps/real/``: the real scenes, ``<scene>/heatmaps.parquet``."""
        return self.data / "heatmaps" / "real"

    def real_scene(self, scene: str) -> Path:
        """``data/heatmaps/real/<scene>/``: one real scene's run (``heatmaps.parquet``)."""
        return self.real_heatmaps / scene

    @property
    def fleet_heatmaps(self) -> Path:
        """``data/heatmaps/fleet/``: the fleet's long recordings, ``<layout>/<run>/``."""
        return self.data / "heatmaps" / "fleet"

    @property
    def average(self) -> Path:
        """``data/average/``: the average heatmaps, ``<layout>/average.parquet``."""
        return self.data / "average"

    def average_of(self, key: str) -> Path:
        """``data/average/<layout>/average.parquet``: one layout's average heatmap."""
        return self.average / key / "average.parquet"

    @property
    def costmaps(self) -> Path:
        """``data/costmaps/``: the cost maps, one folder per layout."""
        return self.data / "costmaps"

    def costmap(self, key: str) -> Path:
        """``data/costmaps/<layout>/``: ``cost.npy``, ``levels.npy``, ``fields.npy``,
        ``groups.json`` and ``runs.json`` of one layout."""
        return self.costmaps / key

    @property
    def beliefs(self) -> Path:
        """``data/beliefs/``: the learned forecaster's beliefs for every second of the runs the
        path follower replays (stage ``beliefs``, :mod:`heatfleet.rl.beliefs`)."""
        return self.data / "beliefs"

    @property
    def forecaster_models(self) -> Path:
        """``models/forecaster/``: the forecaster checkpoints, ``<name>.pt``."""
        return self.models / "forecaster"

    @property
    def rl_models(self) -> Path:
        """``models/rl/``: the RL path follower, ``policy.pt`` and ``spec.json``."""
        return self.models / "rl"

    @property
    def rl_policy(self) -> Path:
        """``models/rl/policy.pt``: the trained path follower."""
        return self.rl_models / "policy.pt"

    def report(self, stage: str) -> Path:
        """``reports/<stage>/``: a stage's metrics, tables and figures (see
        :func:`report_folder`)."""
        return self.reports / report_folder(stage)

    def figures(self, stage: str) -> Path:
        """``reports/<stage>/figures/``: a stage's pictures."""
        return self.report(stage) / "figures"

    @property
    def fleet_tasks(self) -> Path:
        """``reports/fleet/tasks/``: the fleet's generated task lists, ``<layout>.csv``."""
        return self.report("fleet") / "tasks"
