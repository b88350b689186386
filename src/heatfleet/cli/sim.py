"""heatfleet simulate and heatfleet sim …: crowd simulation runs and their pictures."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from heatfleet.cli._common import floats, guard
from heatfleet.errors import InputError

app = typer.Typer(help="Simulation runs: pictures.", no_args_is_help=True)


@guard
def simulate(
    objects_xml: Annotated[Path, typer.Argument(help="Objects.xml layout.")],
    workers: Annotated[
        Path, typer.Option(help="Worker-profile YAML (see conf/workers/seed.yaml).")
    ],
    out: Annotated[Path, typer.Option(help="Run folder to write (replaced whole).")],
    n_workers: Annotated[int, typer.Option(help="Number of workers.")] = 100,
    duration: Annotated[int, typer.Option(help="Simulated seconds.")] = 7200,
    seed: Annotated[int, typer.Option(help="Seed of every random draw.")] = 0,
    cell: Annotated[float, typer.Option(help="Heatmap cell size (m).")] = 1.0,
    bounds: Annotated[
        str | None, typer.Option(help="Heatmap area xmin,ymin,xmax,ymax (default: fitted).")
    ] = None,
    trajectories: Annotated[bool, typer.Option("--trajectories/--no-trajectories")] = False,
    dt: Annotated[float, typer.Option(help="Simulation step (s), dividing 1 s.")] = 0.2,
) -> None:
    """Simulate workers on a layout and record 1 Hz heatmaps (+ usage log, trajectories)."""
    import json

    from heatfleet.layout.objects_xml import read_objects_xml
    from heatfleet.sim.profiles import read_profiles
    from heatfleet.sim.run import simulate_run
    from heatfleet.sim.simulation import SimParams
    from heatfleet.sim.world import build_world

    if duration <= 0:
        raise InputError("--duration", f"must be > 0, got {duration}")
    profiles = read_profiles(workers)
    layout = read_objects_xml(objects_xml)
    b = tuple(floats(bounds, 4, "--bounds")) if bounds else None
    grid = layout.heatmap_grid(cell, b)  # type: ignore[arg-type]
    world = build_world(layout, radius=profiles.radius_m)
    metrics = simulate_run(
        world,
        grid,
        profiles,
        n_workers,
        seed,
        duration,
        out,
        SimParams(dt=dt),
        trajectories,
        progress=True,
    )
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
    from heatfleet.sim.render import render_run

    if not (run_dir / "heatmaps.parquet").is_file():
        raise InputError(run_dir, "not a run folder: no heatmaps.parquet")
    for path in render_run(run_dir, objects_xml, out, seconds):
        typer.echo(f"wrote {path}")
