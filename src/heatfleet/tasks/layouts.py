"""Stage ``layouts`` (workflow steps 2–3): WFC layouts that meet the constraints, measured."""

from __future__ import annotations

import json
import logging
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from heatfleet.config import HeatfleetConfig
from heatfleet.io import atomic_dir, write_text_atomic
from heatfleet.layout.from_picture import rasterize_classes
from heatfleet.layout.generate import Generated, LayoutGenerator, wfc_sample
from heatfleet.layout.generate_tiled import TiledLayoutGenerator, TiledParams
from heatfleet.layout.objects_xml import read_objects_xml
from heatfleet.layout.picture import read_picture, write_picture
from heatfleet.layout.stats import (
    LayoutStats,
    StatsParams,
    stats_of_objects_xml,
    stats_of_picture,
    stats_table,
)
from heatfleet.layout.tiled import read_tileset
from heatfleet.tasks.layout_setup import constraints, generator_params, palette
from heatfleet.viz import plot_pictures, same_canvas
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)

SEED_STRIDE = 100_000
"""Generated layouts draw seeds from ``seed * SEED_STRIDE`` on, one after the other."""


Generator = LayoutGenerator | TiledLayoutGenerator
"""Either model's generator: ``generate(first_seed) -> Generated``."""


def summary(layout_id: str, sample: str, g: Generated, cell_m: float) -> dict[str, Any]:
    """``wfc_<k>.json``: what a generated layout is, how it was found and what it holds."""
    return {
        "id": layout_id,
        "sample": sample,
        "seed": g.seed,
        "attempts": g.attempts,
        "rejections": dict(sorted(g.rejections.items())),
        "size_cells": [int(g.picture.shape[1]), int(g.picture.shape[0])],
        "cell_m": cell_m,
        "stations": len(g.regions.stations),
        "coffee_machines": len(g.regions.coffees),
        "free_share": round(g.check.free_share, 4),
    }


def tiled_params(cfg: HeatfleetConfig, subset: str) -> TiledParams:
    """``layout.tiled`` (with the layout's cell size and structure) as the tiled parameters of
    one subset."""
    t, lay = cfg.layout.tiled, cfg.layout
    return TiledParams(
        tiles_x=t.tiles_x,
        tiles_y=t.tiles_y,
        cell_m=lay.generator.cell_m,
        gate_tiles=t.gate_tiles,
        main_aisles=t.main_aisles,
        station_rows=subset in t.station_rows,
        min_aisle_m=lay.min_aisle_m,
        door_max_m=lay.door_max_m,
        min_room_m2=lay.min_room_m2,
        heuristic=t.heuristic,
        max_attempts=t.max_attempts,
    )


def stats_params(cfg: HeatfleetConfig) -> StatsParams:
    """How the layouts stage measures structure (``layout.min_aisle_m`` … and the overlapping
    model's tile size and symmetry, for the sample fidelity)."""
    lay = cfg.layout
    return StatsParams(
        door_max_m=lay.door_max_m,
        min_room_m2=lay.min_room_m2,
        min_aisle_m=lay.min_aisle_m,
        worker_radius_m=lay.constraints.worker_radius_m,
        max_station_cells=lay.generator.max_station_cells,
        tile_cells=lay.generator.tile_cells,
        symmetry=lay.generator.symmetry,
    )


def make_generators(
    cfg: HeatfleetConfig, ws: Workspace, samples: dict[str, NDArray[np.int64]]
) -> dict[str, Generator]:
    """One generator per sample of ``layout.model``: the overlapping model on the sample, or
    the tiled model on the tileset's subset of the sample's name."""
    cons = constraints(cfg)
    if cfg.layout.model == "tiled":
        xml = ws.samples / f"{cfg.layout.tiled.tileset}.xml"
        return {
            n: TiledLayoutGenerator(read_tileset(xml, n), tiled_params(cfg, n), cons)
            for n in samples
        }
    gen = generator_params(cfg)
    return {n: LayoutGenerator(s, gen, cons) for n, s in samples.items()}


@dataclass
class LayoutSet:
    """The generated layouts: ``(id, sample, result)`` each, and the attempts they took."""

    layouts: list[tuple[str, str, Generated]] = field(default_factory=list)
    rejections: Counter[str] = field(default_factory=Counter)
    attempts: int = 0


def generate_all(cfg: HeatfleetConfig, generators: dict[str, Generator], out: Path) -> LayoutSet:
    """``layout.count`` accepted layouts, samples taken in turn, seeds one after the other,
    written to ``out`` as ``wfc_<k>.png`` and ``wfc_<k>.json``."""
    pal = palette(cfg)
    made = LayoutSet()
    next_seed = cfg.seed * SEED_STRIDE
    for k in tqdm(range(cfg.layout.count), desc="layouts", unit="layout"):
        name = cfg.layout.samples[k % len(cfg.layout.samples)]
        g = generators[name].generate(next_seed)
        next_seed = g.seed + 1
        made.attempts += g.attempts
        made.rejections.update(g.rejections)
        layout_id = f"wfc_{k:03d}"
        write_picture(out / f"{layout_id}.png", g.picture, pal)
        text = json.dumps(
            summary(layout_id, name, g, cfg.layout.generator.cell_m), indent=2, sort_keys=True
        )
        (out / f"{layout_id}.json").write_text(text + "\n")
        made.layouts.append((layout_id, name, g))
    return made


def run_layouts(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Generate ``layout.count`` accepted pictures into ``data/pictures/wfc_<k>.png`` with
    ``wfc_<k>.json`` summaries; measure their structure beside the STAR factory's and the
    samples' (``reports/layouts/stats.md``); draw them all at one scale (``gallery.png``).

    Returns:
        Metrics: accepted layouts, attempts, attempts per accepted layout, rejections by reason,
        the generated set's structure; per-layout statistics under ``detail``.
    """
    ws = Workspace.of(cfg, root)
    pal = palette(cfg)
    samples = {name: read_picture(ws.samples / f"{name}.png", pal) for name in cfg.layout.samples}
    generators = make_generators(cfg, ws, samples)
    with atomic_dir(ws.pictures) as out:
        made = generate_all(cfg, generators, out)
    star = star_picture(cfg, ws)
    stats = measure(cfg, ws, samples, made)
    write_text_atomic(ws.report("layouts") / "stats.md", stats_table(stats))
    draw_gallery(cfg, ws, samples, star, made)
    accepted = cfg.layout.count
    logger.info(
        "layouts: %d accepted of %d attempts (%s model) into %s",
        accepted, made.attempts, cfg.layout.model, ws.pictures,
    )  # fmt: skip
    generated = [stats[layout_id] for layout_id, _, _ in made.layouts]
    return {
        "accepted": accepted,
        "attempts": made.attempts,
        "attempts_per_layout": made.attempts / accepted if accepted else 0.0,
        "rejections": {reason: made.rejections[reason] for reason in sorted(made.rejections)},
        "structure": structure_summary(generated),
        "detail": {name: s.as_dict() for name, s in stats.items()},
    }


def star_picture(cfg: HeatfleetConfig, ws: Workspace) -> NDArray[np.int64]:
    """The STAR factory rasterised on its grid (classes, row 0 at the top)."""
    s = cfg.layout.star_factory
    layout = read_objects_xml(ws.external / s.objects_xml, layout_id=s.id)
    b = s.bounds
    grid = layout.heatmap_grid(s.cell_m, (b[0], b[1], b[2], b[3]) if b else None)
    return rasterize_classes(layout, grid)


def measure(
    cfg: HeatfleetConfig, ws: Workspace, samples: dict[str, NDArray[np.int64]], made: LayoutSet
) -> dict[str, LayoutStats]:
    """Statistics of the STAR factory, every sample (drawn at the overlapping model's tile
    scale) and every generated layout (fidelity against the sample of its name)."""
    params = stats_params(cfg)
    s = cfg.layout.star_factory
    b = s.bounds
    star_box = (b[0], b[1], b[2], b[3]) if b else None
    out = {
        s.id: stats_of_objects_xml(ws.external / s.objects_xml, star_box, s.cell_m, None, params)
    }
    cell = cfg.layout.generator.cell_m
    for name, sample in samples.items():
        drawn = tile_scale(sample, params.tile_cells)
        out[f"sample {name}"] = stats_of_picture(drawn, cell, wfc_sample(sample), params)
    for layout_id, name, g in made.layouts:
        out[layout_id] = stats_of_picture(g.picture, cell, wfc_sample(samples[name]), params)
    return out


def tile_scale(picture: NDArray[np.int64], tile_cells: int) -> NDArray[np.int64]:
    """A picture of tiles ``[h, w]`` drawn in cells ``[h * t, w * t]``."""
    return np.kron(picture, np.ones((tile_cells, tile_cells), dtype=np.int64))


STRUCTURE_MEANS = (
    "walkable_share",
    "aisle_width_median_m",
    "fragment_wall_share",
    "aisle_access_share",
    "tortuosity_median",
    "fidelity_5",
    "fidelity_7",
)
"""Statistics the headline metrics average over the generated layouts."""


def structure_summary(generated: list[LayoutStats]) -> dict[str, float | int]:
    """The generated set's structure: means of :data:`STRUCTURE_MEANS`, rooms counted."""
    rows = [g.as_dict() for g in generated]
    if not rows:
        return {}
    out: dict[str, float | int] = {
        f"{k}_mean": round(float(np.nanmean([r.get(k, np.nan) for r in rows])), 4)
        for k in STRUCTURE_MEANS
    }
    out["rooms_with_door"] = int(sum(r["rooms_with_door"] for r in rows))
    out["closed_rooms"] = int(sum(r["closed_rooms"] for r in rows))
    return out


def draw_gallery(
    cfg: HeatfleetConfig,
    ws: Workspace,
    samples: dict[str, NDArray[np.int64]],
    star: NDArray[np.int64],
    made: LayoutSet,
) -> None:
    """``reports/layouts/gallery.png``: the STAR factory, the samples (or the tileset) and up
    to 12 generated layouts, every picture one pixel a cell on canvases of one size."""
    pal = palette(cfg)
    t = cfg.layout.generator.tile_cells
    first: list[tuple[str, NDArray[np.uint8]]] = [("STAR factory", pal.to_rgb(star))]
    if cfg.layout.model == "tiled":
        sheet = read_tileset(ws.samples / f"{cfg.layout.tiled.tileset}.xml").sheet()
        first.append((f"tileset {cfg.layout.tiled.tileset}", sheet))
    else:
        first += [(f"sample {n}", pal.to_rgb(tile_scale(s, t))) for n, s in samples.items()]
    shown = [(f"{i} ({n}, seed {g.seed})", pal.to_rgb(g.picture)) for i, n, g in made.layouts]
    pictures = same_canvas(first + shown[:12])
    plot_pictures(pictures, ws.report("layouts") / "gallery.png", columns=4)
