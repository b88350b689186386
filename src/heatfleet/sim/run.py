"""One simulation run into a run folder: the function the ``simulate`` stage and CLI call.

``<run_dir>/heatmaps.parquet`` (1 Hz heatmaps), ``usage.parquet`` (the equipment-usage log),
optionally ``trajectories.parquet``; nothing is left behind when the run fails.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import HeatmapMeta
from heatfleet.io import atomic_dir
from heatfleet.sim.params import SimParams
from heatfleet.sim.profiles import WorkerProfiles
from heatfleet.sim.recorders import HeatmapRecorder, Recorders, TrajectoryRecorder, UsageRecorder
from heatfleet.sim.simulation import Simulation
from heatfleet.sim.world import World


def simulate_run(
    world: World,
    grid: GridSpec,
    profiles: WorkerProfiles,
    n_workers: int,
    seed: int,
    duration_s: int,
    run_dir: str | Path,
    params: SimParams | None = None,
    trajectories: bool = False,
    run_id: str | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Simulate and record one run into ``run_dir`` (replaced whole, atomically).

    Returns:
        The run's validity and behaviour metrics (:meth:`RunStats.summary`) with its ids.
    """
    run_dir = Path(run_dir)
    rid = run_id or run_dir.name
    sim = Simulation(world, profiles, n_workers, seed, params)  # validates before any work
    meta = HeatmapMeta(
        grid,
        rid,
        world.layout.layout_id,
        duration_s=duration_s,
        n_workers=n_workers,
        seed=seed,
        human_radius_m=profiles.radius_m,
        source={"simulator": "heatfleet.sim", "dt": sim.params.dt},
    )
    with atomic_dir(run_dir) as tmp:
        recs = [
            HeatmapRecorder(tmp / "heatmaps.parquet", meta, profiles.radius_m),
            UsageRecorder(tmp / "usage.parquet"),
        ]
        if trajectories:
            recs.append(TrajectoryRecorder(tmp / "trajectories.parquet"))
        rec = Recorders(*recs)
        try:
            stats = sim.run(duration_s, rec, progress=progress)
        except BaseException:
            rec.fail()
            rec.close()
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        rec.close()
    return {
        "run_id": rid,
        "layout": world.layout.layout_id,
        "n_workers": n_workers,
        "seed": seed,
        **stats.summary(world),
    }
