"""heatfleet fleet …: logistic task lists and the fleet simulation."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from heatfleet.cli._common import DataOpt, ModelsOpt, guard
from heatfleet.errors import InputError

app = typer.Typer(
    help="The fleet level: logistic task lists, fleet simulation.", no_args_is_help=True
)


@app.command("tasks")
@guard
def fleet_tasks(
    layout: Annotated[Path, typer.Argument(help="A layout folder (data/layouts/<id>).")],
    out: Annotated[Path, typer.Option(help="The task list to write (.csv or .parquet).")],
    duration: Annotated[float, typer.Option(min=1, help="Seconds of tasks to release.")] = 7200,
    seed: Annotated[int, typer.Option(help="Seed of the draws.")] = 0,
    overrides: Annotated[
        list[str] | None, typer.Argument(help="Hydra overrides, e.g. fleet.tasks.rate_per_h=30.")
    ] = None,
) -> None:
    """Generate a task list for a layout from ``fleet.tasks`` (Poisson arrivals between station
    types, priorities, due times)."""
    from heatfleet.config import compose, validate
    from heatfleet.fleet.tasks import generate_tasks, working_stations, write_tasks

    stream = validate(compose(overrides or [])).fleet.tasks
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
    follower: Annotated[
        str | None,
        typer.Option(help="agent | shortest | costmap | replan | replan_oracle (fleet.follower)"),
    ] = None,
    gif: Annotated[bool, typer.Option(help="Also animate fleet.gif_seconds seconds.")] = False,
    data: DataOpt = Path("data"),
    models: ModelsOpt = Path("models"),
    overrides: Annotated[
        list[str] | None, typer.Argument(help="Hydra overrides, e.g. fleet.robots.count=5.")
    ] = None,
) -> None:
    """Simulate the fleet (``fleet``: robots, charger, dispatch) serving a task list through a
    recorded run, moved by the chosen follower; print the KPIs."""
    from heatfleet.config import FOLLOWERS, compose, validate
    from heatfleet.fleet.figures import render_fleet
    from heatfleet.fleet.kpis import fleet_kpis, json_ready, markdown, task_rows
    from heatfleet.fleet.replay import play_fleet
    from heatfleet.fleet.tasks import generate_tasks, read_tasks, working_stations
    from heatfleet.heatmap.parquet import HeatmapFile
    from heatfleet.heatmap.runs import RunInfo
    from heatfleet.io import write_json_atomic
    from heatfleet.rl.scenario import check_unplanned, load_layout, load_run
    from heatfleet.tasks.fleet import FOLLOWER_LABELS

    cfg = validate(compose(overrides or []))
    name = follower or cfg.fleet.follower
    if name not in FOLLOWERS:
        raise InputError("--follower", f"{name!r} is not one of {', '.join(FOLLOWERS)}")
    meta = HeatmapFile(run).meta
    layout = load_layout(data / "layouts", data / "costmaps", meta.layout_id)
    info = RunInfo.read(run)
    check_unplanned([info], {meta.layout_id: layout})
    recording = load_run(info, layout)
    items = (
        read_tasks(tasks)
        if tasks is not None
        else generate_tasks(
            working_stations(data / "layouts" / meta.layout_id),
            cfg.fleet.tasks,
            meta.duration_s,
            cfg.seed,
        )
    )
    f = cfg.fleet
    keep = range(f.gif_start_s, f.gif_start_s + f.gif_seconds) if gif else range(0)
    res = play_fleet(layout, recording, items, f, name, cfg.rl, models, cfg.seed, keep)
    kpis = fleet_kpis(res)
    typer.echo(markdown({meta.layout_id: {name: kpis}}, FOLLOWER_LABELS))
    write_json_atomic(out / "kpis.json", json_ready(kpis))
    write_json_atomic(out / "tasks.json", task_rows(res))
    if gif:
        render_fleet(res, layout, recording, res.charger, out / "fleet.gif", name)
    typer.echo(f"wrote {out}")
