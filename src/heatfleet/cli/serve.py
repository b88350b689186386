"""heatfleet serve and heatfleet replay: the live loop and a recording played into it."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from heatfleet.cli._common import OverridesArg, SeedOpt, configured, floats, guard
from heatfleet.errors import InputError


@guard
def serve(
    overrides: OverridesArg = None,
    host: Annotated[str | None, typer.Option(help="Bind address (default serve.host).")] = None,
    port: Annotated[int | None, typer.Option(help="Port (default serve.port; 0: any).")] = None,
) -> None:
    """Serve one factory's live loop (``serve.*``): detections in; frames, forecasts, cost maps,
    fields, plans and robot commands out; the live page at ``/``. Write endpoints need the
    bearer token in the environment variable ``serve.token_env``."""
    import uvicorn

    from heatfleet.serve.app import create_app
    from heatfleet.serve.service import LiveService

    cfg = configured(overrides)
    token = os.environ.get(cfg.serve.token_env, "")
    if not token:
        raise InputError(
            "serve.token_env",
            f"environment variable {cfg.serve.token_env} is not set (the bearer token the write "
            "endpoints need)",
        )
    service = LiveService(cfg, Path.cwd())
    bind_host = host or cfg.serve.host
    bind_port = cfg.serve.port if port is None else port
    typer.echo(
        f"serving {service.site.layout.key} on http://{bind_host}:{bind_port} "
        f"({len(service.site.cameras)} cameras, {len(service.fleet.robots)} robots, forecaster "
        f"{cfg.serve.forecaster or 'none'})"
    )
    service.start()
    try:
        uvicorn.run(
            create_app(service, token),
            host=bind_host,
            port=bind_port,
            log_level="warning",
            access_log=False,
        )
    finally:
        service.stop()


@guard
def replay(
    source: Annotated[
        Path, typer.Argument(help="A run folder with trajectories.parquet, or a detections file.")
    ],
    url: Annotated[str, typer.Option(help="The service.")] = "http://127.0.0.1:8765",
    speed: Annotated[
        float, typer.Option(min=0, help="× real time (0: as fast as answered).")
    ] = 1.0,
    noise: Annotated[float, typer.Option(min=0, help="Camera position noise (m, s.d.).")] = 0.05,
    fmt: Annotated[
        str,
        typer.Option("--format", help="A detections file's format: csv | eth-obsmat | eth-ucy."),
    ] = "csv",
    frame_period: Annotated[
        float | None, typer.Option(help="Seconds per frame number (eth-obsmat, eth-ucy).")
    ] = None,
    offset: Annotated[
        str | None, typer.Option(help="x,y (m) added to a detections file's positions.")
    ] = None,
    drive: Annotated[
        bool, typer.Option(help="Play ideal robots that follow the commands.")
    ] = False,
    tasks: Annotated[Path | None, typer.Option(help="A task list posted at release.")] = None,
    token_env: Annotated[
        str, typer.Option(help="Variable holding the bearer token.")
    ] = "HEATFLEET_TOKEN",
    seed: SeedOpt = 0,
) -> None:
    """Stream a recorded run (or detection tracks) to a live service as the detections of its
    cameras, each second, at ``--speed`` × real time."""
    from heatfleet.fleet.tasks import read_tasks
    from heatfleet.heatmap.detections import read_detections
    from heatfleet.serve.replay import Client, run_people, track_people
    from heatfleet.serve.replay import replay as play

    if source.is_dir():
        people = run_people(source)
    else:
        det = read_detections(source, fmt, frame_period)  # type: ignore[arg-type]  # checked there
        if offset is not None:
            dx, dy = floats(offset, 2, "--offset")
            det = type(det)(det.t, det.x + dx, det.y + dy, det.track, det.source, det.format)
        people = track_people(det)
    client = Client(url, os.environ.get(token_env))
    stats = play(people, client, speed, noise, seed, drive, read_tasks(tasks) if tasks else ())
    rate = stats.seconds / stats.wall_s if stats.wall_s > 0 else float("inf")
    refused = ", ".join(f"{n} × {code}" for code, n in sorted(stats.refused.items())) or "none"
    typer.echo(
        f"replayed {stats.seconds} s ({stats.batches} batches, {stats.detections} detections) in "
        f"{stats.wall_s:.1f} s ({rate:.1f} × real time); refused: {refused}"
    )
