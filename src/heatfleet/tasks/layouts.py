"""Stage ``layouts`` (workflow steps 2–3): WFC layouts that meet the constraints."""

from __future__ import annotations

import json
import logging
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from heatfleet.config import HeatfleetConfig
from heatfleet.io import atomic_dir
from heatfleet.layout.generate import Generated, GeneratorParams, LayoutGenerator
from heatfleet.layout.picture import read_picture, write_picture
from heatfleet.tasks.layout_setup import constraints, generator_params, palette
from heatfleet.viz import plot_pictures
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)

SEED_STRIDE = 100_000
"""Generated layouts draw seeds from ``seed * SEED_STRIDE`` on, one after the other."""


def summary(layout_id: str, sample: str, g: Generated, params: GeneratorParams) -> dict[str, Any]:
    """``wfc_<k>.json``: what a generated layout is, how it was found and what it holds."""
    return {
        "id": layout_id,
        "sample": sample,
        "seed": g.seed,
        "attempts": g.attempts,
        "rejections": dict(sorted(g.rejections.items())),
        "size_cells": [params.width_cells, params.height_cells],
        "cell_m": params.cell_m,
        "stations": len(g.regions.stations),
        "coffee_machines": len(g.regions.coffees),
        "free_share": round(g.check.free_share, 4),
    }


def run_layouts(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Generate ``layout.count`` accepted pictures, samples taken in turn, into
    ``data/pictures/wfc_<k>.png`` with ``wfc_<k>.json`` summaries; rejections are counted.

    Returns:
        Metrics: accepted layouts, attempts, attempts per accepted layout, rejections by reason.
    """
    pal = palette(cfg)
    params = generator_params(cfg)
    cons = constraints(cfg)
    ws = Workspace.of(cfg, root)
    samples = {name: read_picture(ws.samples / f"{name}.png", pal) for name in cfg.layout.samples}
    generators = {name: LayoutGenerator(s, params, cons) for name, s in samples.items()}
    rejections: Counter = Counter()
    attempts = 0
    next_seed = cfg.seed * SEED_STRIDE
    shown: list[tuple[str, NDArray[np.uint8]]] = []
    with atomic_dir(ws.pictures) as out:
        for k in tqdm(range(cfg.layout.count), desc="layouts", unit="layout"):
            name = cfg.layout.samples[k % len(cfg.layout.samples)]
            g = generators[name].generate(next_seed)
            next_seed = g.seed + 1
            attempts += g.attempts
            rejections.update(g.rejections)
            layout_id = f"wfc_{k:03d}"
            write_picture(out / f"{layout_id}.png", g.picture, pal)
            (out / f"{layout_id}.json").write_text(
                json.dumps(summary(layout_id, name, g, params), indent=2, sort_keys=True) + "\n"
            )
            if len(shown) < 12:
                shown.append((f"{layout_id} ({name}, seed {g.seed})", pal.to_rgb(g.picture)))
    tiles = [(f"sample {n}", pal.to_rgb(s)) for n, s in samples.items()]
    plot_pictures(tiles + shown, ws.report("layouts") / "gallery.png", columns=max(3, len(samples)))
    accepted = cfg.layout.count
    logger.info(
        "layouts: %d accepted of %d attempts on %d samples into %s",
        accepted, attempts, len(samples), ws.pictures,
    )  # fmt: skip
    return {
        "accepted": accepted,
        "attempts": attempts,
        "attempts_per_layout": attempts / accepted if accepted else 0.0,
        "rejections": {reason: rejections[reason] for reason in sorted(rejections)},
    }
