"""The factory tileset of the simple tiled model, designed as text, written in mxgmn's format.

Tiles are ``6 × 6`` cells (6 m at 1 m cells: a working station is ``2 × 6`` m as in STAR).
One character is one cell:

``.`` hall floor, ``r`` room floor, ``d`` a door's opening, ``#`` a room's wall, ``o`` the
outer wall, ``b`` and ``B`` a bay's wall (a spine standing on the outer wall: ``B`` is the end
away from the wall of each of its tiles), ``s`` a working station, ``c`` a coffee machine, ``g``
the gate.

Which tiles may touch follows from their pictures: two orientations may sit side by side when
every pair of cells across their common edge is in :data:`TOUCH`. Hall floor never touches room
floor, so rooms are closed but for their doors; a bay's wall ends on the hall floor only in its
end tile, and ``B`` touches only ``b``, so each spine runs from the outer wall to one end.
:func:`write_tileset` writes the pictures (one pixel a cell, coloured by :data:`COLOURS`) and
every allowed left–right pair as ``<neighbor>`` rules; subsets (``hall``, ``bays``, ``cells``)
choose the tiles of a kind of
factory. Tiles whose pictures contain ``o`` or ``g`` are *border tiles*: the layout generator
allows them only on the output's border, with the outer wall outwards.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from heatfleet.io import atomic_path, write_text_atomic
from heatfleet.layout.picture import COFFEE, FLOOR, GATE, STATION_1, WALL
from heatfleet.layout.tiled import SYMMETRY_CLASSES

TILE_CELLS = 6
"""Cells per tile side."""

CLASSES: dict[str, int] = {
    ".": FLOOR,
    "r": FLOOR,
    "d": FLOOR,
    "#": WALL,
    "o": WALL,
    "b": WALL,
    "B": WALL,
    "s": STATION_1,
    "c": COFFEE,
    "g": GATE,
}
"""The layout class of every tile character (stations get their types after generation)."""

COLOURS: dict[str, tuple[int, int, int]] = {
    ".": (255, 255, 255),
    "r": (236, 232, 214),
    "d": (190, 200, 255),
    "#": (60, 60, 60),
    "o": (20, 20, 20),
    "b": (100, 100, 100),
    "B": (110, 110, 110),
    "s": (230, 25, 75),
    "c": (139, 69, 19),
    "g": (0, 168, 107),
}
"""Tile picture colour of every character."""

_TOUCH_PAIRS = {
    ".": ".s#cdg",
    "r": "rsd",
    "d": "d",
    "#": "#sc",
    "o": "osg",
    "b": "B",
    "s": "s",
    "c": "c",
    "g": "g",
}
TOUCH: frozenset[tuple[str, str]] = frozenset(
    pair for a, partners in _TOUCH_PAIRS.items() for b in partners for pair in ((a, b), (b, a))
)
"""Pairs of characters that may face each other across a tile edge (symmetric: each pair is
listed once above). A room's wall faces the hall, a station, a coffee machine or another room's
wall, never a room's floor: rooms are not cut into smaller ones."""

BORDER_CHARS = frozenset("og")
"""Characters only border tiles hold, on their outer side."""


@dataclass(frozen=True)
class TileDesign:
    """One tile: its picture in orientation 0, symmetry class, weight and subsets."""

    name: str
    rows: tuple[str, ...]
    symmetry: str
    weight: float
    subsets: tuple[str, ...]


ALL = ("hall", "bays", "cells")
TILES: tuple[TileDesign, ...] = (
    TileDesign("floor", ("......",) * 6, "X", 6.0, ALL),
    TileDesign("stations", ("ssssss",) * 2 + ("......",) * 4, "T", 0.5, ALL),
    TileDesign("coffee", ("....cc",) * 2 + ("......",) * 4, "L", 0.08, ALL),
    TileDesign("outer", ("oooooo",) + ("......",) * 5, "T", 3.0, ALL),
    TileDesign("outer_stations", ("oooooo", "ssssss", "ssssss") + ("......",) * 3, "T", 0.6, ALL),
    TileDesign("outer_corner", tuple("." * 5 + "o" for _ in range(5)), "L", 1.0, ALL),
    TileDesign("gate", ("gggggg",) + ("......",) * 5, "T", 1.0, ALL),
    TileDesign("bay_start", ("oooooo",) + ("..bb..",) * 5, "T", 0.6, ("bays",)),
    TileDesign("bay", ("ssBBss",) + ("ssbbss",) * 5, "T", 1.0, ("bays",)),
    TileDesign("bay_end", ("..BB..", "..bb..") + ("......",) * 4, "T", 0.5, ("bays",)),
    TileDesign("room_wall", ("######",) + ("rrrrrr",) * 5, "T", 0.6, ("cells",)),
    TileDesign("room_corner", ("######",) + ("rrrrr#",) * 5, "L", 1.0, ("cells",)),
    TileDesign("room_corner_door", ("##dd##",) + ("rrrrr#",) * 5, "F", 0.7, ("cells",)),
    TileDesign("room_door", ("##dd##",) + ("rrrrrr",) * 5, "T", 1.0, ("cells",)),
    TileDesign(
        "room_stations", ("######", "ssssss", "ssssss") + ("rrrrrr",) * 3, "T", 0.8, ("cells",)
    ),
    TileDesign("room", ("rrrrrr",) * 6, "X", 0.5, ("cells",)),
)
"""The factory's tiles (orientation 0). ``outer_corner``'s top row is ``o`` too (see
:func:`design_picture`); the generator places the gate, so its weight does not matter."""


def design_picture(tile: TileDesign) -> NDArray[np.str_]:
    """Characters ``[6, 6]`` of a tile in orientation 0 (row 0 at the top)."""
    rows = ("o" * TILE_CELLS, *tile.rows) if tile.name == "outer_corner" else tile.rows
    pic = np.array([list(r) for r in rows])
    if pic.shape != (TILE_CELLS, TILE_CELLS) or not set(pic.ravel()) <= set(CLASSES):
        raise ValueError(
            f"tile {tile.name!r} must be {TILE_CELLS}x{TILE_CELLS} of {''.join(CLASSES)}"
        )
    return pic


def orientations(tile: TileDesign) -> list[NDArray[np.str_]]:
    """The tile's orientation pictures as the tiled model turns and mirrors them."""
    count = len(SYMMETRY_CLASSES[tile.symmetry][0])
    pics = [design_picture(tile)]
    for k in range(1, count):
        pics.append(np.rot90(pics[k - 1]) if k < 4 else pics[k - 4][:, ::-1])
    return pics


def may_touch(left: NDArray[np.str_], right: NDArray[np.str_]) -> bool:
    """Whether ``left`` may sit directly left of ``right`` (every facing pair in :data:`TOUCH`)."""
    return all((a, b) in TOUCH for a, b in zip(left[:, -1], right[:, 0], strict=True))


def is_border(picture: NDArray[np.str_]) -> bool:
    """Whether an orientation holds the outer wall or the gate."""
    return bool(set(picture.ravel()) & BORDER_CHARS)


def neighbour_rules(tiles: tuple[TileDesign, ...] = TILES) -> list[tuple[str, str]]:
    """Every allowed left–right pair of orientations, as ``("tile k", "tile k")``."""
    named = [(f"{t.name} {k}", pic) for t in tiles for k, pic in enumerate(orientations(t))]
    return [(a, b) for (a, pa), (b, pb) in itertools.product(named, named) if may_touch(pa, pb)]


def _xml(tiles: tuple[TileDesign, ...]) -> str:
    """The tileset XML: tiles, neighbour rules, subsets."""
    lines = ['<set size="6">', "  <tiles>"]
    lines += [
        f'    <tile name={quoteattr(t.name)} symmetry={quoteattr(t.symmetry)} weight="{t.weight}"/>'
        for t in tiles
    ]
    lines += ["  </tiles>", "  <neighbors>"]
    lines += [
        f"    <neighbor left={quoteattr(a)} right={quoteattr(b)}/>"
        for a, b in neighbour_rules(tiles)
    ]
    lines += ["  </neighbors>", "  <subsets>"]
    for subset in ALL:
        lines.append(f"    <subset name={quoteattr(subset)}>")
        lines += [f"      <tile name={quoteattr(t.name)}/>" for t in tiles if subset in t.subsets]
        lines.append("    </subset>")
    lines += ["  </subsets>", "</set>", ""]
    return "\n".join(lines)


def write_tileset(folder: str | Path, name: str = "factory") -> Path:
    """Write ``<folder>/<name>.xml`` and its tile pictures ``<folder>/<name>/<tile>.png``
    (one pixel a cell); returns the XML's path."""
    folder = Path(folder)
    (folder / name).mkdir(parents=True, exist_ok=True)
    for tile in TILES:
        rgb = np.array([[COLOURS[ch] for ch in row] for row in design_picture(tile)], np.uint8)
        out = folder / name / f"{tile.name}.png"
        with atomic_path(out, suffix=".png") as tmp:
            Image.fromarray(rgb).save(tmp, format="png")
    xml = folder / f"{name}.xml"
    write_text_atomic(xml, _xml(TILES))
    return xml
