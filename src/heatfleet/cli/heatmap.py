"""heatfleet heatmap …: convert raw logs and Parquet runs, import detections, render."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import typer

from heatfleet.cli._common import GridOpt, grid_option, guard
from heatfleet.errors import InputError

app = typer.Typer(help="Heatmap files: convert, import detections, render.", no_args_is_help=True)


@app.command("convert")
@guard
def heatmap_convert(
    src: Annotated[Path, typer.Argument(help="Raw-log folder or .parquet run.")],
    dst: Annotated[Path, typer.Argument(help=".parquet run or raw-log folder (the other kind).")],
    grid: GridOpt = None,
    duration: Annotated[
        int | None, typer.Option(help="Run length in s, for a raw-log folder without meta.json.")
    ] = None,
) -> None:
    """Convert a raw-log folder (STAR Figure 5 files) to Parquet or back, by extension."""
    from heatfleet.heatmap.convert import parquet_to_rawlog, rawlog_meta, rawlog_to_parquet

    if src.suffix == ".parquet" and dst.suffix != ".parquet":
        typer.echo(f"wrote {parquet_to_rawlog(src, dst)} frame files to {dst}")
    elif src.suffix != ".parquet" and dst.suffix == ".parquet":
        spec = grid_option(grid)
        meta = rawlog_to_parquet(
            src, dst, None if spec is None else rawlog_meta(src, spec, duration)
        )
        typer.echo(f"wrote {dst} ({meta.n_frames} frames, grid {meta.grid.nx}×{meta.grid.ny})")
    else:
        raise InputError(dst, "one side must be a .parquet file and the other a raw-log folder")


@app.command("from-detections")
@guard
def heatmap_from_detections(
    file: Annotated[Path, typer.Argument(help="Detections file.")],
    format: Annotated[str, typer.Option("--format", help="csv | eth-obsmat | eth-ucy")] = "csv",
    frame_period: Annotated[
        float | None, typer.Option(help="Seconds per frame number (eth-obsmat, eth-ucy).")
    ] = None,
    cell: Annotated[float, typer.Option(help="Cell size (m) of a fitted grid.")] = 1.0,
    radius: Annotated[float, typer.Option(help="Body radius of a person (m).")] = 0.3,
    grid: GridOpt = None,
    max_gap: Annotated[float, typer.Option(help="Longest track gap interpolated (s).")] = 2.0,
    out: Annotated[Path, typer.Option(help="Output heatmaps .parquet.")] = Path("heatmaps.parquet"),
) -> None:
    """Turn timestamped positions (camera detections, ETH/UCY tracks) into 1 Hz heatmaps."""
    from heatfleet.heatmap.detections import detections_to_heatmaps, read_detections

    det = read_detections(file, format, frame_period)  # type: ignore[arg-type]  # a str from typer: read_detections rejects others
    meta = detections_to_heatmaps(
        det, out, cell=cell, radius=radius, grid=grid_option(grid), max_gap_s=max_gap
    )
    typer.echo(
        f"wrote {out}: {meta.n_frames} s, {meta.n_workers} tracks, grid "
        f"{meta.grid.nx}×{meta.grid.ny} @ {meta.grid.cell:g} m"
    )


@app.command("render")
@guard
def heatmap_render(
    run: Annotated[Path, typer.Argument(help="heatmaps.parquet of a run.")],
    out: Annotated[Path, typer.Option(help=".png (a frame or the average) or .gif (animation).")],
    t: Annotated[int | None, typer.Option(help="Frame time for a .png (default: average).")] = None,
    t0: Annotated[int | None, typer.Option(help="Start of the time range (s).")] = None,
    t1: Annotated[int | None, typer.Option(help="End of the time range (s, exclusive).")] = None,
    statistic: Annotated[
        Literal["occupancy", "mean-count"], typer.Option(help="Average shown.")
    ] = "occupancy",
    fps: Annotated[float, typer.Option(help="GIF frames per second.")] = 5.0,
) -> None:
    """Render a frame, the average over a time range, or an animated GIF of a run."""
    from heatfleet.run_pictures import animate_run, plot_run

    if out.suffix == ".gif":
        typer.echo(f"wrote {out} ({animate_run(run, out, t0, t1, fps)} frames)")
    elif out.suffix == ".png":
        plot_run(run, out, t, (t0, t1), statistic)
        typer.echo(f"wrote {out}")
    else:
        raise InputError(out, "output must end in .png or .gif")
