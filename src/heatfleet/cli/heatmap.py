"""heatfleet heatmap …: convert raw logs and Parquet runs, import detections, render."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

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
    """Convert a raw-log folder (seed Figure 5 files) to Parquet or back, by extension."""
    from heatfleet.heatmap.convert import parquet_to_rawlog, rawlog_to_parquet
    from heatfleet.heatmap.frame import RunMeta
    from heatfleet.heatmap.rawlog import list_frames

    if src.suffix == ".parquet" and dst.suffix != ".parquet":
        n = parquet_to_rawlog(src, dst)
        typer.echo(f"wrote {n} frame files to {dst}")
    elif src.suffix != ".parquet" and dst.suffix == ".parquet":
        meta = None
        spec = grid_option(grid)
        if spec is not None:
            frames = list_frames(src)
            last = frames[-1][0] if frames else 0
            meta = RunMeta(
                spec, run_id=src.name, layout_id="unknown", duration_s=duration or last + 1
            )
        meta = rawlog_to_parquet(src, dst, meta)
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

    det = read_detections(file, format, frame_period)  # type: ignore[arg-type]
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
        str, typer.Option(help="Average shown: occupancy | mean-count.")
    ] = "occupancy",
    fps: Annotated[float, typer.Option(help="GIF frames per second.")] = 5.0,
) -> None:
    """Render a frame, the average over a time range, or an animated GIF of a run."""
    from heatfleet.heatmap.average import average_heatmaps
    from heatfleet.heatmap.convert import objects_path_for
    from heatfleet.heatmap.parquet import HeatmapFile, read_objects
    from heatfleet.viz import animate_heatmaps, plot_heatmap

    f = HeatmapFile(run)
    objects_file = objects_path_for(run)
    objects = read_objects(objects_file) if objects_file.is_file() else None
    if out.suffix == ".gif":
        lo = 0 if t0 is None else t0
        hi = f.meta.duration_s if t1 is None else t1
        n = animate_heatmaps(
            f.iter_frames(lo, hi),
            f.meta.grid,
            out,
            objects,
            fps=fps,
            total=len(range(lo, hi, f.meta.period_s)),
            title=f.meta.run_id,
        )
        typer.echo(f"wrote {out} ({n} frames)")
    elif out.suffix == ".png":
        if t is not None:
            if t % f.meta.period_s or not 0 <= t < f.meta.duration_s:
                raise InputError(
                    "--t", f"{t} is not a frame time of {run} (0..{f.meta.duration_s - 1})"
                )
            counts = f.to_dense(t, t + 1)[0]
            plot_heatmap(counts, f.meta.grid, out, objects, title=f"{f.meta.run_id}  t = {t} s")
        else:
            if statistic not in ("occupancy", "mean-count"):
                raise InputError(
                    "--statistic", f"expected occupancy or mean-count, got {statistic!r}"
                )
            avg = average_heatmaps([run], t0, t1)
            values = avg.occupancy if statistic == "occupancy" else avg.mean_count
            label = "occupancy probability" if statistic == "occupancy" else "mean humans per cell"
            plot_heatmap(
                values,
                f.meta.grid,
                out,
                objects,
                title=f"{f.meta.run_id}: average of {avg.n_frames} frames",
                label=label,
            )
        typer.echo(f"wrote {out}")
    else:
        raise InputError(out, "output must end in .png or .gif")
