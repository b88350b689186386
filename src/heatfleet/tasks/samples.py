"""Stage ``samples`` (workflow step 1): the factory sample pictures for WFC."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from heatfleet.config import HeatfleetConfig
from heatfleet.io import atomic_dir
from heatfleet.layout.factory_tiles import write_tileset
from heatfleet.layout.picture import write_picture
from heatfleet.layout.samples import sample
from heatfleet.tasks.layout_setup import palette
from heatfleet.viz import plot_pictures
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)


def run_samples(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Draw every sample of ``layout.samples`` to ``data/samples/<name>.png`` (one pixel per
    tile), write the factory tileset of the tiled model beside them (``<layout.tiled.tileset>.xml``
    and its tile pictures) and a preview to ``reports/samples/samples.png``."""
    pal = palette(cfg)
    ws = Workspace.of(cfg, root)
    pictures = {name: sample(name) for name in cfg.layout.samples}
    with atomic_dir(ws.samples) as out:
        for name, pic in pictures.items():
            write_picture(out / f"{name}.png", pic, pal)
        write_tileset(out, cfg.layout.tiled.tileset)
    plot_pictures(
        [(f"sample {n}", pal.to_rgb(p)) for n, p in pictures.items()],
        ws.report("samples") / "samples.png",
        columns=len(pictures),
    )
    logger.info("samples: %d sample pictures into %s", len(pictures), ws.samples)
    return {
        name: {"width_tiles": p.shape[1], "height_tiles": p.shape[0]}
        for name, p in pictures.items()
    }
