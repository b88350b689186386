"""heatfleet simulate and heatfleet sim …: crowd simulation runs and their pictures."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from heatfleet.cli._common import (
    BoundsOpt,
    CellOpt,
    ObjectsXmlArg,
    OverridesArg,
    SeedOpt,
    configured,
    guard,
    layout_on_grid,
)
from heatfleet.errors import InputError

app = typer.Typer(help="Simulation runs: pictures.", no_args_is_help=True)


# over 8 arguments: one per typer option (see the note in heatfleet.cli._common)
@guard
def simulate(
    objects_xml: ObjectsXmlArg,
    out: Annotated[Path, typer.Option(help="Run folder to write (replaced whole).")],
    workers: Annotated[
        Path | None, typer.Option(help="Worker-profile YAML (default: the config's workers).")
    ] = None,
    n_workers: Annotated[int, typer.Option(help="Number of workers.")] = 100,
    duration: Annotated[int, typer.Option(min=1, help="Simulated seconds.")] = 7200,
    seed: SeedOpt = 0,
    cell: CellOpt = 1.0,
    bounds: BoundsOpt = None,
    trajectories: Annotated[bool, typer.Option("--trajectories/--no-trajectories")] = False,
    dt: Annotated[
        float | None, typer.Option(help="Simulation step (s), dividing 1 s (sets sim.dt).")
    ] = None,
    world_cache: Annotated[
        bool,
        typer.Option(
            "--world-cache/--no-world-cache",
            help="Keep the built world in $HEATFLEET_CACHE (~/.cache/heatfleet) for the next run.",
        ),
    ] = True,
    overrides: OverridesArg = None,
) -> None:
    """Simulate workers on a layout and record 1 Hz heatmaps (+ usage log, trajectories), with
    the simulation parameters of conf/sim and the overrides."""
    import json
    import os

    from heatfleet.sim.profiles import read_profiles
    from heatfleet.sim.run import Recording, RunSpec, simulate_run
    from heatfleet.sim.world import build_world
    from heatfleet.sim.world_cache import cached_world

    cfg = configured([*(overrides or []), *([] if dt is None else [f"sim.dt={dt}"])])
    profiles = cfg.workers if workers is None else read_profiles(workers)
    layout, grid = layout_on_grid(objects_xml, cell, bounds)
    build = cached_world if world_cache else build_world
    world = build(layout, radius=profiles.radius_m, threads=os.cpu_count() or 1)
    spec = RunSpec(world, profiles, n_workers, seed, duration, cfg.sim.params())
    metrics = simulate_run(spec, Recording(out, grid, trajectories), progress=True)
    typer.echo(json.dumps({k: v for k, v in metrics.items() if k != "stations"}, indent=1))
    typer.echo(f"wrote {out}")


@app.command("render")
@guard
def sim_render(
    run_dir: Annotated[Path, typer.Argument(help="Run folder (heatmaps.parquet, trajectories).")],
    objects_xml: Annotated[Path, typer.Option("--layout", help="The run's Objects.xml.")],
    out: Annotated[Path, typer.Option(help="Folder for the GIF and the average PNG.")],
    seconds: Annotated[int, typer.Option(help="Seconds shown in the GIF.")] = 120,
) -> None:
    """Animated GIF of the workers (or heatmaps) and the average heatmap of a run."""
    from heatfleet.heatmap.parquet import HEATMAPS_FILE
    from heatfleet.sim.render import render_run

    if not (run_dir / HEATMAPS_FILE).is_file():
        raise InputError(run_dir, "not a run folder: no heatmaps.parquet")
    for path in render_run(run_dir, objects_xml, out, seconds):
        typer.echo(f"wrote {path}")
