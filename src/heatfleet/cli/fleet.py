"""heatfleet fleet …: logistic task lists and the fleet simulation."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from heatfleet.cli._common import (
    DataOpt,
    FollowerOpt,
    ModelsOpt,
    OverridesArg,
    SeedOpt,
    configured,
    guard,
)

app = typer.Typer(
    help="The fleet level: logistic task lists, fleet simulation.", no_args_is_help=True
)


@app.command("tasks")
@guard
def fleet_tasks(
    layout: Annotated[Path, typer.Argument(help="A layout folder (data/layouts/<id>).")],
    out: Annotated[Path, typer.Option(help="The task list to write (.csv or .parquet).")],
    duration: Annotated[float, typer.Option(min=1, help="Seconds of tasks to release.")] = 7200,
    seed: SeedOpt = 0,
    overrides: OverridesArg = None,
) -> None:
    """Generate a task list for a layout from ``fleet.tasks`` (Poisson arrivals between station
    types, priorities, due times)."""
    from heatfleet.fleet.tasks import generate_tasks, working_stations, write_tasks

    stream = configured(overrides).fleet.tasks
    tasks = generate_tasks(working_stations(layout), stream, duration, seed)
    write_tasks(out, tasks)
    typer.echo(f"{len(tasks)} task(s); wrote {out}")


@app.command("check-tasks")
@guard
def fleet_check_tasks(
    layout: Annotated[Path, typer.Argument(help="A layout folder (data/layouts/<id>).")],
    tasks: Annotated[Path, typer.Argument(help="A task list (.csv or .parquet).")],
) -> None:
    """Check a user's task list against a layout: columns, values, station names."""
    from heatfleet.fleet.tasks import check_tasks, read_tasks, working_stations

    items = read_tasks(tasks)
    check_tasks(items, working_stations(layout), tasks)
    typer.echo(f"{len(items)} task(s) ok for layout {layout.name}")


@app.command("run")
@guard
def fleet_run(
    run: Annotated[Path, typer.Argument(help="A recorded heatmaps.parquet run to work through.")],
    out: Annotated[Path, typer.Option(help="Folder for kpis.json, tasks.json (and fleet.gif).")],
    tasks: Annotated[
        Path | None, typer.Option(help="A task list (.csv/.parquet); default: from fleet.tasks.")
    ] = None,
    follower: FollowerOpt = None,
    urgent: Annotated[
        bool, typer.Option(help="Urgent tasks driven by fleet.urgency.follower.")
    ] = False,
    gif: Annotated[bool, typer.Option(help="Also animate fleet.gif_seconds seconds.")] = False,
    data: DataOpt = Path("data"),
    models: ModelsOpt = Path("models"),
    overrides: OverridesArg = None,
) -> None:
    """Simulate the fleet (``fleet``: robots, charger, dispatch) serving a task list through a
    recorded run, moved by the chosen follower (default: ``fleet.follower``; with
    ``--urgent``, priority-aware: ``fleet.urgency``); print the KPIs."""
    from heatfleet.fleet.kpis import markdown
    from heatfleet.fleet.replay import Driver, replay_recording
    from heatfleet.followers import fleet_labels
    from heatfleet.workspace import Workspace

    cfg = configured(overrides)
    ws = Workspace.from_data(data, models)
    driver = Driver(follower or cfg.fleet.follower, cfg.rl, ws, urgent)
    kpis = replay_recording(run, out, cfg, driver, tasks, gif)
    typer.echo(markdown(kpis, fleet_labels(cfg.fleet.urgency.follower)))
    typer.echo(f"wrote {out}")


@app.command("compare")
@guard
def fleet_compare(
    sweep_dirs: Annotated[
        list[Path], typer.Argument(help="Hydra multirun folders of fleet jobs (read together).")
    ],
    out: Annotated[
        Path | None, typer.Option(help="Markdown file (default <first sweep>/seeds.md).")
    ] = None,
) -> None:
    """Every fleet row's KPIs over the sweeps' task seeds (mean ± sd [range]) per variant;
    writes the table and the numbers (``.json`` beside it)."""
    from typing import cast

    from heatfleet.fleet.compare import (
        collect_jobs,
        fleet_statistics,
        fleet_table,
        shared_overrides,
    )
    from heatfleet.followers import Follower
    from heatfleet.io import write_json_atomic, write_text_atomic

    jobs = collect_jobs(*sweep_dirs)
    stats = fleet_statistics(jobs)
    urgent = cast(Follower, jobs[0].section["urgency"]["follower"])
    dst = out or sweep_dirs[0] / "seeds.md"
    write_text_atomic(dst, fleet_table(stats, urgent, shared_overrides(jobs)))
    write_json_atomic(dst.with_suffix(".json"), stats)
    typer.echo(f"{len(jobs)} job(s), {len(stats)} variant(s); wrote {dst}")
