"""heatfleet plan …: distance fields and paths on a layout."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from heatfleet.cli._common import BoundsOpt, CellOpt, ObjectsXmlArg, floats, guard, layout_on_grid
from heatfleet.errors import InputError

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from heatfleet.grid import GridSpec
    from heatfleet.layout.objects_xml import FactoryLayout

app = typer.Typer(help="Distance fields and paths on a layout (Field D*).", no_args_is_help=True)

CostOpt = Annotated[
    Path | None, typer.Option(help="Per-cell cost multipliers [ny, nx] (.npy), default 1.")
]
RadiusOpt = Annotated[float, typer.Option(help="Robot radius (m): obstacles grow by it.")]
MethodOpt = Annotated[str, typer.Option(help="field_dstar | dijkstra8")]


def _planning_inputs(
    objects_xml: Path, cell: float, bounds: str | None, cost: Path | None, radius: float
) -> tuple[FactoryLayout, GridSpec, NDArray[np.float64], dict[str, tuple[float, float]]]:
    """Layout, grid, cost grid and access points for the plan commands."""
    from heatfleet.layout.access import access_points
    from heatfleet.layout.raster import walkable_mask
    from heatfleet.planning.costmap import obstacle_cost, read_multipliers

    layout, grid = layout_on_grid(objects_xml, cell, bounds)
    base = None if cost is None else read_multipliers(cost, grid.shape)
    grid_cost = obstacle_cost(grid, ~walkable_mask(layout, grid), radius, base)
    return layout, grid, grid_cost, access_points(layout, grid, 0.3)


def _goal_field(
    grid: GridSpec,
    grid_cost: NDArray[np.float64],
    goals: Sequence[tuple[float, float]],
    method: str,
    option: str,
) -> NDArray[np.float64]:
    """The distance field to ``goals``; a planning error becomes bad input naming ``option``."""
    from heatfleet.planning.costmap import group_goal
    from heatfleet.planning.fields import PlanningError, distance_field

    try:
        return distance_field(grid_cost, group_goal(grid, grid_cost, goals), grid.cell, method)  # type: ignore[arg-type]  # a str from typer: distance_field rejects others
    except PlanningError as exc:
        raise InputError(option, str(exc)) from None


@app.command("field")
@guard
def plan_field(
    objects_xml: ObjectsXmlArg,
    goal: Annotated[str, typer.Option(help="Station name, group (station3, coffee) or x,y.")],
    out: Annotated[Path, typer.Option(help="Output .npy: node values [ny+1, nx+1].")],
    cell: CellOpt = 1.0,
    bounds: BoundsOpt = None,
    cost: CostOpt = None,
    radius: RadiusOpt = 0.35,
    method: MethodOpt = "field_dstar",
) -> None:
    """Distance field to a goal on a layout's grid (Field D*, or Dijkstra-8)."""
    import numpy as np

    from heatfleet.io import atomic_path
    from heatfleet.layout.access import goal_points

    layout, grid, grid_cost, access = _planning_inputs(objects_xml, cell, bounds, cost, radius)
    field = _goal_field(grid, grid_cost, goal_points(goal, layout, access), method, "--goal")
    with atomic_path(out, suffix=".npy") as tmp, open(tmp, "wb") as fh:
        np.save(fh, field)
    reach = float(np.isfinite(field).mean())
    shape = f"[{grid.ny + 1}, {grid.nx + 1}]"
    typer.echo(f"wrote {out}: field {shape} to {goal}, {reach:.0%} of nodes reachable")


# over 8 arguments: one per typer option (see the note in heatfleet.cli._common)
@app.command("path")
@guard
def plan_path(
    objects_xml: ObjectsXmlArg,
    start: Annotated[str, typer.Option("--from", help="Start x,y (m).")],
    to: Annotated[str, typer.Option("--to", help="Station name, group or x,y.")],
    out: Annotated[Path, typer.Option(help="Output picture .png.")],
    cell: CellOpt = 1.0,
    bounds: BoundsOpt = None,
    cost: CostOpt = None,
    radius: RadiusOpt = 0.35,
    method: MethodOpt = "field_dstar",
) -> None:
    """Any-angle path from a point to a goal, drawn over its distance field."""
    from heatfleet.layout.access import goal_points
    from heatfleet.planning.fields import PlanningError
    from heatfleet.planning.paths import extract_path
    from heatfleet.viz import plot_field

    layout, grid, grid_cost, access = _planning_inputs(objects_xml, cell, bounds, cost, radius)
    goals = goal_points(to, layout, access)
    sx, sy = floats(start, 2, "--from")
    field = _goal_field(grid, grid_cost, goals, method, "--from/--to")
    try:
        path = extract_path(field, grid_cost, grid, (sx, sy), goals=goals)
    except PlanningError as exc:
        raise InputError("--from/--to", str(exc)) from None
    plot_field(
        field,
        grid_cost,
        grid,
        [path.points],
        out,
        goals=goals,
        title=f"{layout.layout_id}: {start} → {to}, {path.length:.1f} m",
    )
    typer.echo(
        f"wrote {out}: path of {path.length:.2f} m, cost {path.cost:.2f}, {len(path.points)} points"
    )
