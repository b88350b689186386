"""heatfleet wfc and heatfleet layout …: WFC pictures and factory layouts."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import typer

from heatfleet.cli._common import (
    BoundsOpt,
    CellOpt,
    ObjectsXmlArg,
    OverridesArg,
    bounds_option,
    configured,
    guard,
    layout_on_grid,
)
from heatfleet.errors import InputError

app = typer.Typer(help="Factory layouts (Objects.xml).", no_args_is_help=True)


@guard
def wfc(
    sample: Annotated[Path, typer.Argument(help="Sample picture (PNG).")],
    out: Annotated[Path, typer.Option(help="Output .png.")],
    n: Annotated[int, typer.Option(help="Pattern size N (2-5).")] = 3,
    size: Annotated[int, typer.Option(help="Output width and height.")] = 48,
    width: Annotated[int | None, typer.Option(help="Output width (overrides --size).")] = None,
    height: Annotated[int | None, typer.Option(help="Output height (overrides --size).")] = None,
    periodic: Annotated[bool, typer.Option(help="Wrap the output.")] = False,
    periodic_input: Annotated[bool, typer.Option(help="Wrap the sample.")] = True,
    symmetry: Annotated[int, typer.Option(help="Symmetry variants: 1, 2, 4 or 8.")] = 8,
    ground: Annotated[bool, typer.Option(help="Ground row.")] = False,
    heuristic: Annotated[
        Literal["entropy", "mrv", "scanline"],  # wfc.Heuristic (imported below: numba)
        typer.Option(help="Observation heuristic."),
    ] = "entropy",
    seed: Annotated[int, typer.Option(help="Seed of the first attempt.")] = 0,
    limit: Annotated[int, typer.Option(help="Most observations (-1: no limit).")] = -1,
    max_attempts: Annotated[int, typer.Option(help="Seeds tried after contradictions.")] = 10,
    scale: Annotated[int, typer.Option(help="Pixels per output cell in the PNG.")] = 1,
) -> None:
    """Wave Function Collapse (overlapping model) on any sample picture."""
    from heatfleet.layout.generate import PictureWFC, wfc_picture
    from heatfleet.layout.wfc import WFCContradiction

    for name, value in (("--size", size), ("--width", width), ("--height", height)):
        if value is not None and value <= 0:
            raise InputError(name, f"must be a positive number of cells, got {value}")
    spec = PictureWFC(
        n=n, width=width or size, height=height or size, periodic=periodic,
        periodic_input=periodic_input, symmetry=symmetry, ground=ground,
        heuristic=heuristic,
        seed=seed, max_attempts=max_attempts, limit=limit,
    )  # fmt: skip
    try:
        patterns, result = wfc_picture(sample, out, spec, scale)
    except WFCContradiction as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None
    state = "complete" if result.complete else "stopped at the step limit (undecided cells grey)"
    typer.echo(
        f"wrote {out}: {patterns} patterns, seed {result.seed}, "
        f"{result.attempts} attempt(s), {result.steps} observations, {state}"
    )


@guard
def wfc_tiled(  # one argument per option (see cli/_common.py)
    tileset: Annotated[Path, typer.Argument(help="Tileset XML (mxgmn's simple tiled format).")],
    out: Annotated[Path, typer.Option(help="Output .png.")],
    size: Annotated[int, typer.Option(help="Output width and height in tiles.")] = 24,
    subset: Annotated[str | None, typer.Option(help="The tileset's subset to use.")] = None,
    periodic: Annotated[bool, typer.Option(help="Wrap the output.")] = False,
    heuristic: Annotated[
        Literal["entropy", "mrv", "scanline"], typer.Option(help="Observation heuristic.")
    ] = "entropy",
    seed: Annotated[int, typer.Option(help="Seed of the first attempt.")] = 0,
    max_attempts: Annotated[int, typer.Option(help="Seeds tried after contradictions.")] = 10,
    limit: Annotated[int, typer.Option(help="Most observations (-1: no limit).")] = -1,
) -> None:
    """Wave Function Collapse (simple tiled model) on a tileset."""
    from heatfleet.layout.tiled import TiledRun, tiled_picture
    from heatfleet.layout.wfc import WFCContradiction

    if size <= 0:
        raise InputError("--size", f"must be a positive number of tiles, got {size}")
    run = TiledRun(size, size, periodic, heuristic, seed, max_attempts, limit)
    try:
        tiles, result = tiled_picture(tileset, out, run, subset)
    except WFCContradiction as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None
    state = "complete" if result.complete else "stopped at the step limit (undecided cells grey)"
    typer.echo(
        f"wrote {out}: {tiles} orientations, seed {result.seed}, "
        f"{result.attempts} attempt(s), {result.steps} observations, {state}"
    )


@app.command("stats")
@guard
def layout_stats(
    objects_xml: Annotated[list[Path], typer.Argument(help="Objects.xml files.")],
    cell: CellOpt = 1.0,
    bounds: BoundsOpt = None,
) -> None:
    """Layout statistics (walkable share, aisle widths, wall fragments, rooms, aisle access,
    tortuosity), one Markdown table row per layout."""
    from heatfleet.layout.stats import stats_of_objects_xml, stats_table

    box = bounds_option(bounds)
    rows = {str(p): stats_of_objects_xml(p, box, cell) for p in objects_xml}
    typer.echo(stats_table(rows), nl=False)


@app.command("show")
@guard
def layout_show(
    objects_xml: ObjectsXmlArg,
    out: Annotated[Path, typer.Option(help="Output .png.")],
    cell: CellOpt = 1.0,
    bounds: BoundsOpt = None,
) -> None:
    """Draw a layout: exact footprints over the cells each object overlaps."""
    from heatfleet.layout.raster import rasterize_objects
    from heatfleet.viz import plot_layout

    layout, grid = layout_on_grid(objects_xml, cell, bounds)
    plot_layout(layout, grid, rasterize_objects(layout, grid), out)
    typer.echo(f"wrote {out} ({len(layout.objects)} objects, grid {grid.nx}×{grid.ny})")


@app.command("prepare")
@guard
def layout_prepare(
    objects_xml: ObjectsXmlArg,
    out: Annotated[Path, typer.Option(help="The layout folder to write (data/layouts/<id>).")],
    cell: CellOpt = 1.0,
    bounds: BoundsOpt = None,
    overrides: OverridesArg = None,
) -> None:
    """Turn your own factory's Objects.xml into the layout folder the simulator, the RL, the
    fleet and the live service read (objects per cell, walkable mask, grid, picture, stations
    with access points); its id is the folder's name."""
    from heatfleet.io import atomic_dir
    from heatfleet.layout.folder import objects_xml_config, write_layout_folder
    from heatfleet.layout.objects_xml import read_objects_xml
    from heatfleet.layout.picture import Palette

    cfg = configured(overrides)
    layout = read_objects_xml(objects_xml, layout_id=out.name)
    grid = layout.heatmap_grid(cell, bounds_option(bounds))
    picture, stations = objects_xml_config(layout, grid, cfg.layout.constraints.worker_radius_m)
    with atomic_dir(out) as tmp:
        pal = Palette.from_mapping(cfg.layout.palette)
        write_layout_folder(tmp, layout, grid, picture, pal, stations)
    n = sum(s["kind"] == "station" for s in stations)
    typer.echo(f"wrote {out} (grid {grid.nx}×{grid.ny} of {cell} m, {n} working stations)")
