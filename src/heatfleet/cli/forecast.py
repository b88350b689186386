"""heatfleet forecast …: predictions from a checkpoint, sweep comparisons."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from heatfleet.cli._common import guard

app = typer.Typer(
    help="Heatmap forecasters: predict from a history, compare experiments.", no_args_is_help=True
)


@app.command("predict")
@guard
def forecast_predict(
    checkpoint: Annotated[Path, typer.Argument(help="A models/forecaster/<name>.pt checkpoint.")],
    run: Annotated[Path, typer.Argument(help="A heatmaps.parquet run (the history).")],
    t: Annotated[int, typer.Option(help="Forecast the seconds from t on, from those before.")],
    out: Annotated[Path, typer.Option(help="Beliefs [P, ny, nx] as .npy; a .png is drawn beside.")],
    layout: Annotated[
        Path | None,
        typer.Option(help="The run's layout folder (data/layouts/<id>): features and nodes."),
    ] = None,
) -> None:
    """Forecast occupancy beliefs for the next P seconds of a recorded run at second t."""
    import json

    from heatfleet.forecast.figures import save_forecast
    from heatfleet.forecast.predict import forecast_run

    fc = forecast_run(checkpoint, run, t, layout)
    title = f"{checkpoint.stem} on {fc.meta.layout_id}/{fc.meta.run_id} at t={t} s"
    png = save_forecast(out, fc.beliefs, fc.truth, fc.meta.grid, fc.objects, title)
    summary = {"p": fc.beliefs.shape[0], "q": fc.q, "latency_ms": round(1000 * fc.latency_s, 2)}
    summary["mean_belief"] = float(fc.beliefs.mean())
    typer.echo(json.dumps(summary))
    typer.echo(f"wrote {out} and {png}")


@app.command("compare")
@guard
def forecast_compare(
    sweep_dir: Annotated[Path, typer.Argument(help="A Hydra multirun folder of forecaster jobs.")],
    out: Annotated[
        Path | None, typer.Option(help="Markdown file (default <sweep>/tables.md).")
    ] = None,
) -> None:
    """STAR's experiment tables (4, 5, 6; 2–3 by worker count) from a sweep's jobs."""
    from heatfleet.forecast.compare import collect_jobs, compare_tables
    from heatfleet.io import write_text_atomic

    jobs = collect_jobs(sweep_dir)
    dst = out or sweep_dir / "tables.md"
    write_text_atomic(dst, compare_tables(jobs))
    typer.echo(f"{len(jobs)} job(s); wrote {dst}")
