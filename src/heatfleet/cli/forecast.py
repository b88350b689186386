"""heatfleet forecast …: predictions from a checkpoint, sweep comparisons."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from heatfleet.cli._common import guard
from heatfleet.errors import InputError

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
    import time

    import numpy as np

    from heatfleet.forecast.features import reachable_cells
    from heatfleet.forecast.figures import plot_predicted_heatmaps
    from heatfleet.forecast.predict import Forecaster
    from heatfleet.heatmap.parquet import HeatmapFile, read_objects
    from heatfleet.io import atomic_path

    f = HeatmapFile(run)
    objects = nodes = None
    if layout is not None:
        objects = read_objects(layout / "objects.parquet")
        nodes = reachable_cells(np.load(layout / "walkable.npy"))
    model = Forecaster(checkpoint, f.meta.grid, objects, nodes)
    if not model.q <= t <= f.meta.n_frames:
        raise InputError(run, f"--t must lie in {model.q}..{f.meta.n_frames}, got {t}")
    history = f.to_dense(t - model.q, t)
    start = time.perf_counter()
    beliefs = model.predict(history)
    latency = time.perf_counter() - start
    with atomic_path(out, suffix=".npy") as tmp, open(tmp, "wb") as fh:
        np.save(fh, beliefs)
    truth = f.to_dense(t, min(t + model.p, f.meta.n_frames))
    shown = np.zeros_like(beliefs)
    shown[: truth.shape[0]] = truth > 0
    png = out.with_suffix(".png")
    plot_predicted_heatmaps(
        beliefs.reshape(model.p, -1),
        shown.reshape(model.p, -1),
        f.meta.grid,
        objects,
        png,
        f"{checkpoint.stem} on {f.meta.layout_id}/{f.meta.run_id} at t={t} s",
    )
    summary = {"p": model.p, "q": model.q, "latency_ms": round(1000 * latency, 2)}
    summary["mean_belief"] = float(beliefs.mean())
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
    """The seed's experiment tables (4, 5, 6; 2–3 by worker count) from a sweep's jobs."""
    from heatfleet.forecast.compare import collect_jobs, compare_tables
    from heatfleet.io import write_text_atomic

    jobs = collect_jobs(sweep_dir)
    dst = out or sweep_dir / "tables.md"
    write_text_atomic(dst, compare_tables(jobs))
    typer.echo(f"{len(jobs)} job(s); wrote {dst}")
