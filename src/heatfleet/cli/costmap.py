"""heatfleet costmap …: cost maps of your own layout from your own runs, without the DAG."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from heatfleet.cli._common import DataOpt, configured, guard
from heatfleet.errors import InputError

app = typer.Typer(help="Cost maps from recorded runs (STAR §5.2).", no_args_is_help=True)


@app.command("build")
@guard
def costmap_build(
    runs: Annotated[list[Path], typer.Argument(help="heatmaps.parquet files of the layout.")],
    layout: Annotated[Path, typer.Option(help="The layout folder (heatfleet layout prepare).")],
    data: DataOpt = Path("data"),
    overrides: Annotated[
        list[str] | None,
        typer.Option("--set", help="A Hydra override of conf/, e.g. costmap.thresholds=[0.1,0.3]."),
    ] = None,
) -> None:
    """Average the runs' heatmaps and price the layout (``costmap.*``): writes
    ``<data>/average/<id>/average.parquet`` and ``<data>/costmaps/<id>/`` (cost map, levels,
    station-group fields), what `heatfleet serve`, the RL and the fleet read."""
    import json

    from heatfleet.grid import GridSpec
    from heatfleet.heatmap.average import average_heatmaps, write_average
    from heatfleet.heatmap.parquet import GRID_FILE, HeatmapFile
    from heatfleet.io import atomic_dir
    from heatfleet.planning.layout_cost import price_occupancy, write_layout_cost

    grid_file = layout / GRID_FILE
    if not grid_file.is_file():
        raise InputError(grid_file, "missing: not a layout folder (heatfleet layout prepare)")
    grid = GridSpec.from_dict(json.loads(grid_file.read_text()))
    for run in runs:
        if HeatmapFile(run).meta.grid != grid:
            raise InputError(run, f"lies on another grid than layout {layout.name} ({grid})")
    avg = average_heatmaps(runs)
    key = layout.name
    rule = configured(overrides).costmap
    cost = price_occupancy(layout, avg.occupancy, sorted(avg.runs), rule)
    write_average(data / "average" / key / "average.parquet", avg)
    with atomic_dir(data / "costmaps" / key) as tmp:
        tmp.rmdir()  # write_layout_cost makes it
        metrics = write_layout_cost(cost, tmp)
    typer.echo(
        f"priced {key} from {len(runs)} run(s), {avg.n_frames} frames: {metrics['groups']} "
        f"station groups, mean cost {metrics['mean_cost']:.2f}; wrote {data / 'costmaps' / key}"
    )
