"""heatfleet wfc and heatfleet layout …: WFC pictures and factory layouts."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from heatfleet.cli._common import floats, guard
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
    periodic: Annotated[
        bool, typer.Option("--periodic/--no-periodic", help="Wrap the output.")
    ] = False,
    periodic_input: Annotated[
        bool, typer.Option("--periodic-input/--no-periodic-input", help="Wrap the sample.")
    ] = True,
    symmetry: Annotated[int, typer.Option(help="Symmetry variants: 1, 2, 4 or 8.")] = 8,
    ground: Annotated[bool, typer.Option("--ground/--no-ground", help="Ground row.")] = False,
    heuristic: Annotated[str, typer.Option(help="entropy | mrv | scanline")] = "entropy",
    seed: Annotated[int, typer.Option(help="Seed of the first attempt.")] = 0,
    limit: Annotated[int, typer.Option(help="Most observations (-1: no limit).")] = -1,
    max_attempts: Annotated[int, typer.Option(help="Seeds tried after contradictions.")] = 10,
    scale: Annotated[int, typer.Option(help="Pixels per output cell in the PNG.")] = 1,
) -> None:
    """Wave Function Collapse (overlapping model) on any sample picture."""
    import numpy as np
    from PIL import Image

    from heatfleet.io import atomic_path
    from heatfleet.layout.picture import read_indexed
    from heatfleet.layout.wfc import OverlappingWFC, WFCContradiction, WFCError

    for name, value in (("--size", size), ("--width", width), ("--height", height)):
        if value is not None and value <= 0:
            raise InputError(name, f"must be a positive number of cells, got {value}")
    indices, colours = read_indexed(sample)
    try:
        model = OverlappingWFC(
            indices,
            n=n,
            width=width or size,
            height=height or size,
            periodic_input=periodic_input,
            periodic=periodic,
            symmetry=symmetry,
            ground=ground,
            heuristic=heuristic,  # type: ignore[arg-type]
        )
        result = model.run(seed=seed, max_attempts=max_attempts, limit=limit)
    except WFCError as exc:
        raise InputError(sample, str(exc)) from None
    except WFCContradiction as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None
    rgb = np.where(result.image[..., None] >= 0, colours[result.image.clip(0)], 128).astype(
        np.uint8
    )
    if scale > 1:
        rgb = np.kron(rgb, np.ones((scale, scale, 1), dtype=np.uint8))
    with atomic_path(out, suffix=".png") as tmp:
        Image.fromarray(rgb).save(tmp, format="PNG")
    state = "complete" if result.complete else "stopped at the step limit (undecided cells grey)"
    typer.echo(
        f"wrote {out}: {model.patterns.count} patterns, seed {result.seed}, "
        f"{result.attempts} attempt(s), {result.steps} observations, {state}"
    )


@app.command("show")
@guard
def layout_show(
    objects_xml: Annotated[Path, typer.Argument(help="Objects.xml simulation config.")],
    out: Annotated[Path, typer.Option(help="Output .png.")],
    cell: Annotated[float, typer.Option(help="Cell size of the rasterisation (m).")] = 1.0,
    bounds: Annotated[
        str | None, typer.Option(help="Heatmap area xmin,ymin,xmax,ymax (default: fitted).")
    ] = None,
) -> None:
    """Draw a layout: exact footprints over the cells each object overlaps."""
    from heatfleet.layout.objects_xml import read_objects_xml
    from heatfleet.layout.raster import rasterize_objects
    from heatfleet.viz import plot_layout

    layout = read_objects_xml(objects_xml)
    b = tuple(floats(bounds, 4, "--bounds")) if bounds else None
    grid = layout.heatmap_grid(cell, b)  # type: ignore[arg-type]
    plot_layout(layout, grid, rasterize_objects(layout, grid), out)
    typer.echo(f"wrote {out} ({len(layout.objects)} objects, grid {grid.nx}×{grid.ny})")
