"""Layout pictures: PNGs of one pixel per cell, mapped to cell classes by a palette.

Classes: ``FLOOR`` 0, ``WALL`` 1, ``STATION`` 2–9 (types 1–8), ``COFFEE`` 10, ``GATE`` 11. A
picture's row 0 is its top (the largest y of the layout); :func:`to_grid_rows` flips it to the
grid's bottom-up rows.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image, UnidentifiedImageError

from heatfleet.errors import LayoutFormatError
from heatfleet.io import atomic_path

FLOOR, WALL = 0, 1
STATION_1 = 2  # station type k has class STATION_1 + k - 1
COFFEE, GATE = 10, 11
CLASS_NAMES = ("floor", "wall", *(f"station{k}" for k in range(1, 9)), "coffee", "gate")


def station_class(station_type: int) -> int:
    """Class index of working-station type 1–8."""
    return STATION_1 + station_type - 1


def is_station(classes: NDArray[np.integer]) -> NDArray[np.bool_]:
    """Mask of station pixels (any type)."""
    return (classes >= STATION_1) & (classes < STATION_1 + 8)


def _rgb(text: str, key: str) -> tuple[int, int, int]:
    s = str(text).lstrip("#")
    if len(s) != 6 or any(ch not in "0123456789abcdefABCDEF" for ch in s):
        raise LayoutFormatError("palette", f"{key} must be a colour '#rrggbb', got {text!r}")
    return (int(s[0:2], 16), int(s[2:4], 16), int(s[4:6], 16))


@dataclass(frozen=True)
class Palette:
    """RGB colour of every class, in class order ``[12, 3]``."""

    colours: NDArray[np.uint8]

    @classmethod
    def from_mapping(cls, data: Mapping[str, str]) -> Palette:
        """Build from ``{class name: '#rrggbb'}`` with every class of :data:`CLASS_NAMES`."""
        missing = [n for n in CLASS_NAMES if n not in data]
        extra = [k for k in data if k not in CLASS_NAMES]
        if missing or extra:
            raise LayoutFormatError(
                "palette",
                f"needs exactly the classes {', '.join(CLASS_NAMES)}; "
                f"missing {missing}, unknown {extra}",
            )
        colours = np.array([_rgb(data[n], n) for n in CLASS_NAMES], dtype=np.uint8)
        if len({tuple(c) for c in colours.tolist()}) != len(CLASS_NAMES):
            raise LayoutFormatError("palette", "two classes share a colour")
        return cls(colours)

    def to_rgb(self, classes: NDArray[np.integer]) -> NDArray[np.uint8]:
        """RGB image ``[H, W, 3]`` of a class picture ``[H, W]``."""
        return self.colours[np.asarray(classes)]

    def to_classes(
        self, rgb: NDArray[np.uint8], source: str | Path = "<image>"
    ) -> NDArray[np.int64]:
        """Class picture ``[H, W]`` of an RGB image; colours outside the palette are errors."""
        flat = rgb.reshape(-1, 3).astype(np.int64)
        keys = (flat[:, 0] << 16) | (flat[:, 1] << 8) | flat[:, 2]
        pal = self.colours.astype(np.int64)
        pal_keys = (pal[:, 0] << 16) | (pal[:, 1] << 8) | pal[:, 2]
        order = np.argsort(pal_keys)
        pos = np.searchsorted(pal_keys[order], keys).clip(0, len(pal_keys) - 1)
        ok = pal_keys[order][pos] == keys
        if not ok.all():
            k = int(np.argmax(~ok))
            y, x = divmod(k, rgb.shape[1])
            colour = "#{:02x}{:02x}{:02x}".format(*flat[k])
            raise LayoutFormatError(
                source,
                f"pixel ({x}, {y}) has colour {colour}, which is not in the palette "
                f"({', '.join(CLASS_NAMES)})",
            )
        classes: NDArray[np.int64] = order[pos].reshape(rgb.shape[:2])
        return classes


def read_rgb(path: str | Path) -> NDArray[np.uint8]:
    """Read a PNG as RGB ``[H, W, 3]``; fully transparent pixels are errors."""
    path = Path(path)
    try:
        with Image.open(path) as im:
            rgba = np.asarray(im.convert("RGBA"))
    except (OSError, UnidentifiedImageError) as exc:
        raise LayoutFormatError(path, f"not a readable picture: {exc}") from exc
    if (rgba[..., 3] < 255).any():
        raise LayoutFormatError(path, "picture has transparent pixels; layouts must be opaque")
    return np.ascontiguousarray(rgba[..., :3])


def read_picture(path: str | Path, palette: Palette) -> NDArray[np.int64]:
    """Read a layout picture as classes ``[H, W]`` (row 0 at the top)."""
    return palette.to_classes(read_rgb(path), path)


def write_picture(path: str | Path, classes: NDArray[np.integer], palette: Palette) -> None:
    """Write a class picture as an RGB PNG, atomically."""
    with atomic_path(path, suffix=".png") as tmp:
        Image.fromarray(palette.to_rgb(classes)).save(tmp, format="PNG")


def read_indexed(path: str | Path) -> tuple[NDArray[np.int64], NDArray[np.uint8]]:
    """Read any picture as colour indices ``[H, W]`` and its colours ``[C, 3]`` (in order of
    first appearance, row by row), for WFC on arbitrary samples."""
    rgb = read_rgb(path)
    flat = rgb.reshape(-1, 3)
    colours, first, inverse = np.unique(flat, axis=0, return_index=True, return_inverse=True)
    rank = np.empty(len(colours), dtype=np.int64)
    rank[np.argsort(first)] = np.arange(len(colours))
    return rank[inverse.reshape(-1)].reshape(rgb.shape[:2]), colours[np.argsort(first)]


def write_indexed(
    path: str | Path, image: NDArray[np.integer], colours: NDArray[np.uint8], scale: int = 1
) -> None:
    """Write colour indices ``[H, W]`` (-1: undecided, drawn grey) in ``colours`` as an RGB
    PNG of ``scale`` pixels a cell, atomically."""
    rgb = np.where(image[..., None] >= 0, colours[image.clip(0)], 128).astype(np.uint8)
    if scale > 1:
        rgb = np.kron(rgb, np.ones((scale, scale, 1), dtype=np.uint8))
    with atomic_path(path, suffix=".png") as tmp:
        Image.fromarray(rgb).save(tmp, format="PNG")


def to_grid_rows(picture: NDArray[np.integer]) -> NDArray[np.integer]:
    """Picture rows (top first) → grid rows (bottom first), ``[ny, nx]``."""
    return np.asarray(picture)[::-1]
