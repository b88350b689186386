"""The ``heatfleet`` command line: thin wrappers that parse, call the library and write."""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer

from heatfleet.errors import ConfigError, InputError
from heatfleet.grid import GridError, GridSpec

app = typer.Typer(
    help="heatfleet: human-aware fleet management of factory AMRs.",
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,  # a traceback must not print a run's arrays
)
heatmap_app = typer.Typer(
    help="Heatmap files: convert, import detections, render.", no_args_is_help=True
)
layout_app = typer.Typer(help="Factory layouts (Objects.xml).", no_args_is_help=True)
config_app = typer.Typer(help="The composed Hydra configuration.", no_args_is_help=True)
sim_app = typer.Typer(help="Simulation runs: pictures.", no_args_is_help=True)
plan_app = typer.Typer(
    help="Distance fields and paths on a layout (Field D*).", no_args_is_help=True
)
app.add_typer(heatmap_app, name="heatmap")
app.add_typer(layout_app, name="layout")
app.add_typer(config_app, name="config")
app.add_typer(plan_app, name="plan")
app.add_typer(sim_app, name="sim")
forecast_app = typer.Typer(
    help="Heatmap forecasters: predict from a history, compare experiments.", no_args_is_help=True
)
app.add_typer(forecast_app, name="forecast")
rl_app = typer.Typer(
    help="The RL path follower: evaluate against the baselines, render an episode.",
    no_args_is_help=True,
)
app.add_typer(rl_app, name="rl")
fleet_app = typer.Typer(
    help="The fleet level: logistic task lists, fleet simulation.", no_args_is_help=True
)
app.add_typer(fleet_app, name="fleet")

F = TypeVar("F", bound=Callable[..., Any])


def _print_version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        typer.echo(f"heatfleet {version('heatfleet')}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_print_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """heatfleet: human-aware fleet management of factory AMRs."""


def _guard(fn: F) -> F:
    """Turn bad-input errors into one line on stderr and exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except (InputError, ConfigError, GridError) as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from None

    return wrapper  # type: ignore[return-value]


def _floats(text: str, n: int, what: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != n:
        raise InputError(what, f"expected {n} comma-separated numbers, got {text!r}")
    return values


def _grid_option(text: str | None) -> GridSpec | None:
    if text is None:
        return None
    x0, y0, cell, nx, ny = _floats(text, 5, "--grid")
    if nx != int(nx) or ny != int(ny):
        raise InputError("--grid", f"nx and ny must be whole numbers, got {text!r}")
    return GridSpec(x0, y0, cell, int(nx), int(ny))


GridOpt = Annotated[
    str | None, typer.Option(help="Grid as x0,y0,cell,nx,ny (metres; cells of the seed order).")
]


@heatmap_app.command("convert")
@_guard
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
        spec = _grid_option(grid)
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


@heatmap_app.command("from-detections")
@_guard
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
        det, out, cell=cell, radius=radius, grid=_grid_option(grid), max_gap_s=max_gap
    )
    typer.echo(
        f"wrote {out}: {meta.n_frames} s, {meta.n_workers} tracks, grid "
        f"{meta.grid.nx}×{meta.grid.ny} @ {meta.grid.cell:g} m"
    )


@heatmap_app.command("render")
@_guard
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


@app.command("wfc")
@_guard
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


@layout_app.command("show")
@_guard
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
    b = tuple(_floats(bounds, 4, "--bounds")) if bounds else None
    grid = layout.heatmap_grid(cell, b)  # type: ignore[arg-type]
    plot_layout(layout, grid, rasterize_objects(layout, grid), out)
    typer.echo(f"wrote {out} ({len(layout.objects)} objects, grid {grid.nx}×{grid.ny})")


def _planning_inputs(
    objects_xml: Path, cell: float, bounds: str | None, cost: Path | None, radius: float
):  # type: ignore[no-untyped-def]
    """Layout, grid, cost grid and access points for the plan commands."""
    import numpy as np

    from heatfleet.layout.access import access_points
    from heatfleet.layout.objects_xml import read_objects_xml
    from heatfleet.layout.raster import walkable_mask
    from heatfleet.planning.costmap import cost_map

    layout = read_objects_xml(objects_xml)
    b = tuple(_floats(bounds, 4, "--bounds")) if bounds else None
    grid = layout.heatmap_grid(cell, b)  # type: ignore[arg-type]
    obstacles = ~walkable_mask(layout, grid)
    if cost is None:
        base = np.ones(grid.shape)
    else:
        try:
            base = np.load(cost, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise InputError(cost, f"not a readable .npy cost grid: {exc}") from None
        if base.shape != grid.shape:
            raise InputError(
                cost, f"cost grid has shape {base.shape}, the layout's grid {grid.shape}"
            )
    grid_cost = cost_map(grid, np.zeros(grid.shape), obstacles, [1.0], [1.0, 1.0], radius) * base
    return layout, grid, grid_cost, access_points(layout, grid, 0.3)


def _goal_points(spec: str, layout, access) -> list[tuple[float, float]]:  # type: ignore[no-untyped-def]
    """Goal points of --goal/--to: a station or coffee label, a group, or 'x,y'."""
    if spec in access:
        return [access[spec]]
    group = [
        access[o.label]
        for o in layout.objects
        if o.label in access
        and (f"station{o.station_type}" == spec or (spec == "coffee" and o.kind == "coffee"))
    ]
    if group:
        return group
    if "," in spec:
        x, y = _floats(spec, 2, "--goal")
        return [(x, y)]
    raise InputError(
        "--goal",
        f"{spec!r} is no station, group (station1..8, coffee) or x,y; "
        f"stations: {', '.join(sorted(access))}",
    )


PlanOpts = {
    "cell": typer.Option(help="Cell size (m)."),
    "bounds": typer.Option(help="Grid area xmin,ymin,xmax,ymax (default: fitted)."),
    "cost": typer.Option(help="Per-cell cost multipliers [ny, nx] (.npy), default 1."),
    "radius": typer.Option(help="Robot radius (m): obstacles grow by it."),
    "method": typer.Option(help="field_dstar | dijkstra8"),
}


def _goal_field(grid, grid_cost, goals, method: str, option: str):  # type: ignore[no-untyped-def]
    """The distance field to ``goals``; a planning error becomes bad input naming ``option``."""
    from heatfleet.planning.costmap import group_goal
    from heatfleet.planning.fields import PlanningError, distance_field

    try:
        return distance_field(grid_cost, group_goal(grid, grid_cost, goals), grid.cell, method)  # type: ignore[arg-type]
    except PlanningError as exc:
        raise InputError(option, str(exc)) from None


@plan_app.command("field")
@_guard
def plan_field(
    objects_xml: Annotated[Path, typer.Argument(help="Objects.xml layout.")],
    goal: Annotated[str, typer.Option(help="Station name, group (station3, coffee) or x,y.")],
    out: Annotated[Path, typer.Option(help="Output .npy: node values [ny+1, nx+1].")],
    cell: Annotated[float, PlanOpts["cell"]] = 1.0,
    bounds: Annotated[str | None, PlanOpts["bounds"]] = None,
    cost: Annotated[Path | None, PlanOpts["cost"]] = None,
    radius: Annotated[float, PlanOpts["radius"]] = 0.35,
    method: Annotated[str, PlanOpts["method"]] = "field_dstar",
) -> None:
    """Distance field to a goal on a layout's grid (Field D*, or Dijkstra-8)."""
    import numpy as np

    from heatfleet.io import atomic_path

    layout, grid, grid_cost, access = _planning_inputs(objects_xml, cell, bounds, cost, radius)
    field = _goal_field(grid, grid_cost, _goal_points(goal, layout, access), method, "--goal")
    with atomic_path(out, suffix=".npy") as tmp, open(tmp, "wb") as fh:
        np.save(fh, field)
    reach = float(np.isfinite(field).mean())
    shape = f"[{grid.ny + 1}, {grid.nx + 1}]"
    typer.echo(f"wrote {out}: field {shape} to {goal}, {reach:.0%} of nodes reachable")


@plan_app.command("path")
@_guard
def plan_path(
    objects_xml: Annotated[Path, typer.Argument(help="Objects.xml layout.")],
    start: Annotated[str, typer.Option("--from", help="Start x,y (m).")],
    to: Annotated[str, typer.Option("--to", help="Station name, group or x,y.")],
    out: Annotated[Path, typer.Option(help="Output picture .png.")],
    cell: Annotated[float, PlanOpts["cell"]] = 1.0,
    bounds: Annotated[str | None, PlanOpts["bounds"]] = None,
    cost: Annotated[Path | None, PlanOpts["cost"]] = None,
    radius: Annotated[float, PlanOpts["radius"]] = 0.35,
    method: Annotated[str, PlanOpts["method"]] = "field_dstar",
) -> None:
    """Any-angle path from a point to a goal, drawn over its distance field."""
    from heatfleet.planning.fields import PlanningError
    from heatfleet.planning.paths import extract_path
    from heatfleet.viz import plot_field

    layout, grid, grid_cost, access = _planning_inputs(objects_xml, cell, bounds, cost, radius)
    goals = _goal_points(to, layout, access)
    sx, sy = _floats(start, 2, "--from")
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


@app.command("simulate")
@_guard
def simulate(
    objects_xml: Annotated[Path, typer.Argument(help="Objects.xml layout.")],
    workers: Annotated[
        Path, typer.Option(help="Worker-profile YAML (see conf/workers/seed.yaml).")
    ],
    out: Annotated[Path, typer.Option(help="Run folder to write (replaced whole).")],
    n_workers: Annotated[int, typer.Option(help="Number of workers.")] = 100,
    duration: Annotated[int, typer.Option(help="Simulated seconds.")] = 7200,
    seed: Annotated[int, typer.Option(help="Seed of every random draw.")] = 0,
    cell: Annotated[float, typer.Option(help="Heatmap cell size (m).")] = 1.0,
    bounds: Annotated[
        str | None, typer.Option(help="Heatmap area xmin,ymin,xmax,ymax (default: fitted).")
    ] = None,
    trajectories: Annotated[bool, typer.Option("--trajectories/--no-trajectories")] = False,
    dt: Annotated[float, typer.Option(help="Simulation step (s), dividing 1 s.")] = 0.2,
) -> None:
    """Simulate workers on a layout and record 1 Hz heatmaps (+ usage log, trajectories)."""
    import json

    from heatfleet.layout.objects_xml import read_objects_xml
    from heatfleet.sim.profiles import read_profiles
    from heatfleet.sim.run import simulate_run
    from heatfleet.sim.simulation import SimParams
    from heatfleet.sim.world import build_world

    if duration <= 0:
        raise InputError("--duration", f"must be > 0, got {duration}")
    profiles = read_profiles(workers)
    layout = read_objects_xml(objects_xml)
    b = tuple(_floats(bounds, 4, "--bounds")) if bounds else None
    grid = layout.heatmap_grid(cell, b)  # type: ignore[arg-type]
    world = build_world(layout, radius=profiles.radius_m)
    metrics = simulate_run(
        world,
        grid,
        profiles,
        n_workers,
        seed,
        duration,
        out,
        SimParams(dt=dt),
        trajectories,
        progress=True,
    )
    typer.echo(json.dumps({k: v for k, v in metrics.items() if k != "stations"}, indent=1))
    typer.echo(f"wrote {out}")


@sim_app.command("render")
@_guard
def sim_render(
    run_dir: Annotated[Path, typer.Argument(help="Run folder (heatmaps.parquet, trajectories).")],
    objects_xml: Annotated[Path, typer.Option("--layout", help="The run's Objects.xml.")],
    out: Annotated[Path, typer.Option(help="Folder for the GIF and the average PNG.")],
    seconds: Annotated[int, typer.Option(help="Seconds shown in the GIF.")] = 120,
) -> None:
    """Animated GIF of the workers (or heatmaps) and the average heatmap of a run."""
    from heatfleet.sim.render import render_run

    if not (run_dir / "heatmaps.parquet").is_file():
        raise InputError(run_dir, "not a run folder: no heatmaps.parquet")
    for path in render_run(run_dir, objects_xml, out, seconds):
        typer.echo(f"wrote {path}")


@forecast_app.command("predict")
@_guard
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


@forecast_app.command("compare")
@_guard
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


PolicyOpt = Annotated[Path, typer.Option(help="A trained policy (its spec.json beside it).")]
DataOpt = Annotated[Path, typer.Option(help="The pipeline's data folder (layouts, costmaps).")]
ModelsOpt = Annotated[Path, typer.Option(help="The models folder (a learned forecaster).")]


@rl_app.command("evaluate")
@_guard
def rl_evaluate(
    runs: Annotated[list[Path], typer.Argument(help="heatmaps.parquet runs to replay.")],
    policy: PolicyOpt = Path("models/rl/policy.pt"),
    data: DataOpt = Path("data"),
    models: ModelsOpt = Path("models"),
    episodes: Annotated[int, typer.Option(min=1, help="Episodes (round robin over runs).")] = 20,
    seed: Annotated[int, typer.Option(help="Seed of the episodes drawn.")] = 0,
    with_baselines: Annotated[
        bool, typer.Option("--baselines/--no-baselines", help="Also play (a)-(d).")
    ] = True,
    out: Annotated[Path | None, typer.Option(help="Write every episode as JSON here.")] = None,
) -> None:
    """Play the agent (and the planning baselines) on the same random episodes of the runs
    given; print the comparison table."""
    import numpy as np

    from heatfleet.config import compose, validate
    from heatfleet.io import write_json_atomic
    from heatfleet.rl.agent import load_policy, replay_env
    from heatfleet.rl.baselines import baselines
    from heatfleet.rl.evaluate import as_rows, compare, markdown, model_policy, play_all
    from heatfleet.rl.scenario import sample_episodes

    model, env_cfg = load_policy(policy)
    env = replay_env(data, models, runs, env_cfg, evaluated=True)
    eps = sample_episodes(
        np.random.default_rng(seed),
        env.runs,
        env.pairs,
        episodes,
        env.episode_frames,
        None,
        env.history_s,
    )
    policies = {"agent": model_policy(model)}
    if with_baselines:
        policies.update(baselines(validate(compose()).rl.baselines))
    res = play_all(env, eps, policies)
    reference = "shortest" if with_baselines else "agent"
    summary, ratios = compare(res, reference)
    typer.echo(markdown({"replay": summary}, {"replay": ratios}, reference))
    if out is not None:
        write_json_atomic(
            out,
            {
                "summary": summary,
                "ratios": ratios,
                "results": {k: as_rows(v) for k, v in res.items()},
            },
        )
        typer.echo(f"wrote {out}")


@rl_app.command("render")
@_guard
def rl_render(
    run: Annotated[Path, typer.Argument(help="A heatmaps.parquet run to replay.")],
    out: Annotated[Path, typer.Option(help="The GIF to write.")],
    start: Annotated[str | None, typer.Option(help="Start station (default: random).")] = None,
    goal: Annotated[str | None, typer.Option(help="Goal station (default: random).")] = None,
    t0: Annotated[
        int | None, typer.Option(help="First second of the run (default: random).")
    ] = None,
    follower: Annotated[
        str, typer.Option(help="agent | shortest | costmap | replan | replan_oracle")
    ] = "agent",
    seconds: Annotated[int, typer.Option(min=1, help="Seconds shown at most.")] = 120,
    policy: PolicyOpt = Path("models/rl/policy.pt"),
    data: DataOpt = Path("data"),
    models: ModelsOpt = Path("models"),
    seed: Annotated[int, typer.Option(help="Seed of what is drawn at random.")] = 0,
) -> None:
    """GIF of one episode: the robot, the workers' heatmap and the forecast layer."""
    import json

    import numpy as np

    from heatfleet.config import compose, validate
    from heatfleet.rl.agent import load_policy, replay_env
    from heatfleet.rl.baselines import baselines
    from heatfleet.rl.evaluate import model_policy
    from heatfleet.rl.figures import render_episode
    from heatfleet.rl.scenario import Episode, sample_episodes

    model, env_cfg = load_policy(policy)
    env = replay_env(data, models, [run], env_cfg, evaluated=False)
    ep = sample_episodes(
        np.random.default_rng(seed),
        env.runs,
        env.pairs,
        1,
        env.episode_frames,
        None,
        env.history_s,
    )[0]
    lay = env.layouts[env.runs[0].layout_id]
    for name, value in (("--start", start), ("--goal", goal)):
        if value is not None and value not in lay.access:
            raise InputError(
                name,
                f"no station {value!r} in layout {lay.key!r} "
                f"(stations: {', '.join(sorted(lay.access))})",
            )
    ep = Episode(0, ep.t0 if t0 is None else t0, start or ep.start, goal or ep.goal)
    policies = {"agent": model_policy(model), **baselines(validate(compose()).rl.baselines)}
    if follower not in policies:
        raise InputError("--follower", f"one of {', '.join(policies)}, got {follower!r}")
    info = render_episode(
        env, ep, policies[follower], out, seconds, title=f"{follower}: {ep.start} -> {ep.goal}"
    )
    keys = ("is_success", "occupied_s", "exposure", "path_m")
    typer.echo(json.dumps({k: info.get(k) for k in keys}))
    typer.echo(f"wrote {out}")


@fleet_app.command("tasks")
@_guard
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


@fleet_app.command("check-tasks")
@_guard
def fleet_check_tasks(
    layout: Annotated[Path, typer.Argument(help="A layout folder (data/layouts/<id>).")],
    tasks: Annotated[Path, typer.Argument(help="A task list (.csv or .parquet).")],
) -> None:
    """Check a user's task list against a layout: columns, values, station names."""
    from heatfleet.fleet.tasks import check_tasks, read_tasks, working_stations

    items = read_tasks(tasks)
    check_tasks(items, working_stations(layout), tasks)
    typer.echo(f"{len(items)} task(s) ok for layout {layout.name}")


@fleet_app.command("run")
@_guard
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


@config_app.command("show")
@_guard
def config_show(
    overrides: Annotated[
        list[str] | None, typer.Argument(help="Hydra overrides, e.g. profile=tiny.")
    ] = None,
) -> None:
    """Print the validated configuration composed from conf/ (what params.yaml holds)."""
    from heatfleet.config import compose, to_yaml

    typer.echo(to_yaml(compose(overrides or [])), nl=False)


@config_app.command("write-params")
@_guard
def config_write_params(
    overrides: Annotated[list[str] | None, typer.Argument(help="Hydra overrides.")] = None,
    out: Annotated[Path, typer.Option(help="Destination.")] = Path("params.yaml"),
) -> None:
    """Compose conf/ (with overrides) into params.yaml, as DVC's Hydra composition does."""
    from heatfleet.config import compose, to_yaml
    from heatfleet.io import write_text_atomic

    write_text_atomic(out, to_yaml(compose(overrides or [])))
    typer.echo(f"wrote {out}")


def main() -> None:
    """Entry point of the ``heatfleet`` console script."""
    app()


if __name__ == "__main__":
    main()
