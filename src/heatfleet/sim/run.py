"""One simulation run into a run folder: the function the ``simulate`` stage and CLI call,
given what is simulated (:class:`RunSpec`) and where and what is recorded (:class:`Recording`).

``<run_dir>/heatmaps.parquet`` (1 Hz heatmaps), ``usage.parquet`` (the equipment-usage log),
``temporary.parquet`` when the run has temporary obstacles (``sim.temporary_obstacles``),
optionally ``trajectories.parquet``; nothing is left behind when the run fails. A run with a
drawn behaviour (:mod:`heatfleet.sim.randomize`) records it in its heatmaps' metadata, as
``source["behaviour"]`` (:meth:`Behaviour.from_source` reads it back).
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from heatfleet.grid import GridSpec, box_cells
from heatfleet.heatmap.frame import HeatmapMeta
from heatfleet.heatmap.parquet import HEATMAPS_FILE, TEMPORARY_FILE, write_temporary
from heatfleet.heatmap.temporary import TemporaryObject, TemporaryObjects
from heatfleet.io import atomic_dir
from heatfleet.sim.obstacles import PlacedObstacle
from heatfleet.sim.params import SimParams
from heatfleet.sim.profiles import WorkerProfiles
from heatfleet.sim.randomize import Behaviour
from heatfleet.sim.recorders import (
    HeatmapRecorder,
    Recorder,
    Recorders,
    TrajectoryRecorder,
    UsageRecorder,
)
from heatfleet.sim.simulation import Simulation
from heatfleet.sim.world import World


@dataclass(frozen=True)
class RunSpec:
    """What one run simulates: ``n_workers`` workers of ``profiles`` on ``world`` for
    ``duration_s`` seconds, drawn with ``seed``, with the numerical ``params`` (None: the
    defaults of :class:`SimParams`) and the run's drawn ``behaviour`` over both (None: them as
    they are)."""

    world: World
    profiles: WorkerProfiles
    n_workers: int
    seed: int
    duration_s: int
    params: SimParams | None = None
    behaviour: Behaviour | None = None

    def behaved(self) -> tuple[WorkerProfiles, SimParams | None]:
        """The profiles and parameters the run simulates: ``behaviour`` applied over
        ``profiles`` and ``params``, or, without one, them as they are."""
        if self.behaviour is None:
            return self.profiles, self.params
        return self.behaviour.apply(self.profiles, self.params or SimParams())


@dataclass(frozen=True)
class Recording:
    """Where and what one run records: its folder ``run_dir`` (whose name is the run id), the
    heatmaps' ``grid``, and whether the trajectories too."""

    run_dir: Path
    grid: GridSpec
    trajectories: bool = False


def simulate_run(spec: RunSpec, out: Recording, progress: bool = False) -> dict[str, Any]:
    """Simulate ``spec`` and record it as ``out`` asks into ``out.run_dir`` (replaced whole,
    atomically); ``progress``: show a progress bar.

    Returns:
        The run's validity and behaviour metrics (:meth:`RunStats.summary`) with its ids and,
        when it has one, its drawn behaviour (``behaviour``, as its metadata's ``source``).
    """
    run_dir = out.run_dir
    rid = run_dir.name
    world = spec.world
    profiles, params = spec.behaved()
    sim = Simulation(world, profiles, spec.n_workers, spec.seed, params)  # validates first
    drawn = {} if spec.behaviour is None else {"behaviour": spec.behaviour.record()}
    meta = HeatmapMeta(
        out.grid,
        rid,
        world.layout.layout_id,
        duration_s=spec.duration_s,
        n_workers=spec.n_workers,
        seed=spec.seed,
        human_radius_m=profiles.radius_m,
        source={"simulator": "heatfleet.sim", "dt": sim.params.dt, **drawn},
        temporary_objects=sim.params.temporary_obstacles.rate_per_h > 0,
    )
    with atomic_dir(run_dir) as tmp:
        recs: list[Recorder] = [
            HeatmapRecorder(tmp / HEATMAPS_FILE, meta, profiles.radius_m),
            UsageRecorder(tmp / "usage.parquet"),
        ]
        if out.trajectories:
            recs.append(TrajectoryRecorder(tmp / "trajectories.parquet"))
        rec = Recorders(*recs)
        try:
            stats = sim.run(spec.duration_s, rec, progress=progress)
        except BaseException:
            rec.fail()
            rec.close()
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        rec.close()
        if meta.temporary_objects:
            objects = recorded_objects(sim.obstacles.placed(spec.duration_s), out.grid)
            write_temporary(tmp / TEMPORARY_FILE, objects, rid)
    return {
        "run_id": rid,
        "layout": world.layout.layout_id,
        "n_workers": spec.n_workers,
        "seed": spec.seed,
        **drawn,
        **stats.summary(world),
    }


def recorded_objects(placed: list[PlacedObstacle], grid: GridSpec) -> TemporaryObjects:
    """The obstacles that stood, as the heatmaps list them: the cells of ``grid`` each one's
    footprint overlaps (one off the grid is left out)."""
    rows = []
    for o in placed:
        cells = box_cells(grid, o.x, o.y, o.length, o.width, o.yaw_deg)
        if cells.size:
            rows.append(TemporaryObject(o.name, o.kind, o.t_from, o.t_to, tuple(cells.tolist())))
    return TemporaryObjects(grid.n_cells, tuple(rows))
