"""Regions of a layout picture: exact rectangle covers of walls, stations, coffee machines, gates.

Every object heatfleet writes is an axis-aligned box, so every class region is cut into
rectangles that cover it exactly (greedy: grow right, then down); rasterising the boxes at the
picture's cell size gives the picture back. Station rectangles longer than ``max_station_cells``
are split into near-equal pieces, each one working station.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from heatfleet.layout.picture import COFFEE, GATE, STATION_1, WALL


@dataclass(frozen=True, order=True)
class Rect:
    """Pixels ``rows r0..r1-1`` × ``columns c0..c1-1`` of a picture (row 0 at the top)."""

    r0: int
    c0: int
    r1: int
    c1: int

    @property
    def height(self) -> int:
        """Rows covered."""
        return self.r1 - self.r0

    @property
    def width(self) -> int:
        """Columns covered."""
        return self.c1 - self.c0

    def cells(self) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Rows and columns of every pixel."""
        rr, cc = np.mgrid[self.r0 : self.r1, self.c0 : self.c1]
        return rr.ravel(), cc.ravel()


def cover_rectangles(mask: NDArray[np.bool_]) -> list[Rect]:
    """An exact cover of ``mask`` by disjoint rectangles, in scan order (deterministic)."""
    mask = np.asarray(mask, dtype=bool)
    todo = mask.copy()
    h, w = todo.shape
    rects = []
    for r in range(h):
        c = 0
        while c < w:
            if not todo[r, c]:
                c += 1
                continue
            c1 = c
            while c1 < w and todo[r, c1]:
                c1 += 1
            r1 = r + 1
            while r1 < h and todo[r1, c:c1].all():
                r1 += 1
            todo[r:r1, c:c1] = False
            rects.append(Rect(r, c, r1, c1))
            c = c1
    return rects


def split_long(rect: Rect, max_len: int) -> list[Rect]:
    """Split a rectangle along its long side into near-equal pieces of at most ``max_len``."""
    long = max(rect.height, rect.width)
    if long <= max_len:
        return [rect]
    k = -(-long // max_len)
    edges = [round(i * long / k) for i in range(k + 1)]
    if rect.height >= rect.width:
        return [
            Rect(rect.r0 + a, rect.c0, rect.r0 + b, rect.c1) for a, b in itertools.pairwise(edges)
        ]
    return [Rect(rect.r0, rect.c0 + a, rect.r1, rect.c0 + b) for a, b in itertools.pairwise(edges)]


@dataclass(frozen=True)
class Regions:
    """The objects a picture describes, as rectangles.

    Attributes:
        walls: wall rectangles.
        stations: ``(rect, station type)`` per working station.
        coffees: coffee-machine rectangles.
        gates: gate rectangles.
    """

    walls: list[Rect]
    stations: list[tuple[Rect, int]]
    coffees: list[Rect]
    gates: list[Rect]


def extract_regions(picture: NDArray[np.integer], max_station_cells: int) -> Regions:
    """Rectangles of every class of a class picture ``[H, W]``."""
    picture = np.asarray(picture)
    stations: list[tuple[Rect, int]] = []
    for k in range(1, 9):
        for rect in cover_rectangles(picture == STATION_1 + k - 1):
            stations.extend((piece, k) for piece in split_long(rect, max_station_cells))
    return Regions(
        walls=cover_rectangles(picture == WALL),
        stations=stations,
        coffees=cover_rectangles(picture == COFFEE),
        gates=cover_rectangles(picture == GATE),
    )
