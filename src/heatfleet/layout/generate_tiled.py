"""Factory layouts by the simple tiled model: tileset → WFC over tiles → typed picture → checks.

The output is ``tiles_x × tiles_y`` tiles of the factory tileset
(:mod:`heatfleet.layout.factory_tiles`). Constraints enter as *fixed cells* before the first
observation: the border holds border tiles only, with their outer wall outwards (corners on the
corners); ``gate_tiles`` gate tiles sit in the top row at a seeded column; optionally *main
aisles* of plain floor run from the gate down to the bottom wall and across the middle. Every
working station is the station cells of one tile (``2 × 6`` cells); stations get types 1–8 in a
seeded order, each the least used type that no touching station has, so touching stations never
share a type and the picture's regions give the tiles' stations back. A layout is accepted when
it passes :func:`heatfleet.layout.constraints.check_layout`; a contradiction or a failed check
rejects the seed and the next is tried, at most ``max_attempts`` times.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from heatfleet.errors import InputError
from heatfleet.layout.constraints import Check, Constraints, check_layout
from heatfleet.layout.factory_tiles import BORDER_CHARS, CLASSES, COLOURS
from heatfleet.layout.generate import Generated, first_accepted
from heatfleet.layout.picture import COFFEE, FLOOR, STATION_1, station_class
from heatfleet.layout.regions import Rect, Regions, cover_rectangles, extract_regions
from heatfleet.layout.stats import aisle_area, find_rooms
from heatfleet.layout.tiled import SimpleTiledWFC, TiledResult, Tileset
from heatfleet.layout.wfc import Heuristic, WFCContradiction

TOP, RIGHT, BOTTOM, LEFT = 0, 1, 2, 3
"""Sides of a tile."""


@dataclass(frozen=True)
class TiledParams:
    """How tiled layouts are generated.

    Attributes:
        tiles_x, tiles_y: output size in tiles.
        cell_m: cell size (m); a tile is the tileset's tile size in cells.
        gate_tiles: gate width in tiles.
        main_aisles: fix plain floor from the gate to the bottom wall and across the middle.
        station_rows: fix rows of stations along both sides of the cross aisle (facing it;
            with ``main_aisles``).
        min_aisle_m: every station's access point must lie on an aisle at least this wide
            that connects to the gate (:func:`heatfleet.layout.stats.aisle_area`).
        door_max_m, min_room_m2: rooms as :func:`heatfleet.layout.stats.find_rooms` finds
            them; a room without a door rejects the layout.
        heuristic: WFC heuristic.
        max_attempts: seeds tried per accepted layout.
    """

    tiles_x: int = 16
    tiles_y: int = 16
    cell_m: float = 1.0
    gate_tiles: int = 1
    main_aisles: bool = True
    station_rows: bool = False
    min_aisle_m: float = 2.0
    door_max_m: float = 2.5
    min_room_m2: float = 16.0
    heuristic: Heuristic = "entropy"
    max_attempts: int = 200

    def __post_init__(self) -> None:
        for name in ("tiles_x", "tiles_y", "gate_tiles", "max_attempts"):
            if getattr(self, name) <= 0:
                raise ValueError(f"tiled.{name} must be > 0, got {getattr(self, name)}")
        if min(self.tiles_x, self.tiles_y) < 4 or self.gate_tiles + 2 > self.tiles_x:
            raise ValueError(
                f"tiled: {self.tiles_x}x{self.tiles_y} tiles cannot hold corners and a "
                f"{self.gate_tiles}-tile gate (at least 4x4 and gate_tiles + 2 wide)"
            )


def tile_characters(tileset: Tileset) -> NDArray[np.str_]:
    """The characters ``[T, s, s]`` of every orientation, read back from its colours.

    Raises:
        InputError: naming the tileset and tile when a pixel has no character's colour.
    """
    pics = tileset.pictures
    out = np.full(pics.shape[:3], "", dtype="<U1")
    for ch, rgb in COLOURS.items():
        out[(pics == np.array(rgb, dtype=np.uint8)).all(axis=-1)] = ch
    bad = np.argwhere(out == "")
    if bad.size:
        t, r, c = (int(v) for v in bad[0])
        raise InputError(
            tileset.source,
            f"tile {tileset.names[t]!r} pixel ({r}, {c}) has colour {tuple(pics[t, r, c])}, "
            f"no character of the factory tileset ({' '.join(COLOURS)})",
        )
    return out


def _outer_sides(chars: NDArray[np.str_]) -> frozenset[int]:
    """The sides of an orientation ``[s, s]`` made wholly of outer wall or gate."""
    edges = {TOP: chars[0], RIGHT: chars[:, -1], BOTTOM: chars[-1], LEFT: chars[:, 0]}
    return frozenset(side for side, e in edges.items() if set(e.tolist()) <= BORDER_CHARS)


def _cell_sides(tx: int, ty: int, x: int, y: int) -> frozenset[int]:
    """The sides of tile ``(x, y)`` on the output's border."""
    sides = {TOP: y == 0, BOTTOM: y == ty - 1, LEFT: x == 0, RIGHT: x == tx - 1}
    return frozenset(s for s, on in sides.items() if on)


class TiledLayoutGenerator:
    """Generates accepted layout pictures from one subset of the factory tileset."""

    def __init__(self, tileset: Tileset, params: TiledParams, constraints: Constraints) -> None:
        self.tileset = tileset
        self.params = params
        self.constraints = constraints
        self.chars = tile_characters(tileset)
        self.classes: NDArray[np.int64] = np.vectorize(CLASSES.__getitem__, otypes=[np.int64])(
            self.chars
        )
        self.sides = [_outer_sides(c) for c in self.chars]
        self.gates = np.array([(c == "g").any() for c in self.chars])
        self.border = np.array([bool(set(c.ravel().tolist()) & BORDER_CHARS) for c in self.chars])
        floor = [t for t, c in enumerate(self.chars) if (c == ".").all()]
        if not floor or not self.gates.any():
            raise InputError(tileset.source, "the tileset needs a plain floor tile and a gate tile")
        self.floor = floor[0]
        self.model = SimpleTiledWFC(
            tileset, params.tiles_x, params.tiles_y, periodic=False, heuristic=params.heuristic
        )

    def allowed(self, gate_at: int) -> NDArray[np.bool_]:
        """Fixed cells ``[tiles_y, tiles_x, T]``: border tiles on the border with their outer
        wall outwards, the gate at columns ``gate_at…``, main aisles of floor."""
        p = self.params
        tx, ty = p.tiles_x, p.tiles_y
        mask = np.zeros((ty, tx, self.tileset.count), dtype=np.bool_)
        for y in range(ty):
            for x in range(tx):
                want = _cell_sides(tx, ty, x, y)
                is_gate = y == 0 and gate_at <= x < gate_at + p.gate_tiles
                for t in range(self.tileset.count):
                    mask[y, x, t] = self.sides[t] == want and (
                        bool(self.gates[t]) == is_gate or not want
                    )
        if p.main_aisles:
            self._fix_aisles(mask, gate_at)
        return mask

    def _fix_aisles(self, mask: NDArray[np.bool_], gate_at: int) -> None:
        """Fix the main aisles (and the station rows along the cross aisle) in ``mask``."""
        p = self.params
        tx, ty = p.tiles_x, p.tiles_y
        middle = ty // 2
        aisle = range(gate_at, gate_at + p.gate_tiles)
        if p.station_rows:
            above, below = self.facing_rows()
            for y, t in ((middle - 1, above), (middle + 1, below)):
                for x in set(range(1, tx - 1)) - set(aisle):
                    mask[y, x] = False
                    mask[y, x, t] = True
        for x in aisle:
            mask[1 : ty - 1, x] = False
            mask[1 : ty - 1, x, self.floor] = True
        mask[middle, 1 : tx - 1] = False
        mask[middle, 1 : tx - 1, self.floor] = True

    def facing_rows(self) -> tuple[int, int]:
        """The station-row orientations whose stations lie along the tile's bottom and top
        edge (the rows above and below an aisle, facing it)."""
        s = self.tileset.tile_size

        def row(at: slice) -> int:
            rest = np.ones((s, s), dtype=bool)
            rest[at] = False
            for t, c in enumerate(self.chars):
                if (c[at] == "s").all() and (c[rest] == ".").all():
                    return t
            raise InputError(self.tileset.source, "the tileset needs a plain station-row tile")

        return row(slice(s - 2, s)), row(slice(0, 2))

    def picture(self, result: TiledResult) -> NDArray[np.int64]:
        """The class picture ``[tiles_y * s, tiles_x * s]`` of a complete result."""
        s = self.tileset.tile_size
        pics: NDArray[np.int64] = self.classes[result.tiles]  # [ty, tx, s, s]
        out: NDArray[np.int64] = pics.transpose(0, 2, 1, 3).reshape(result.tiles.shape[0] * s, -1)
        return out

    def stations(self, result: TiledResult) -> list[Rect]:
        """Every working station: the station cells of each tile, in scan order."""
        s = self.tileset.tile_size
        out = []
        for (y, x), t in np.ndenumerate(result.tiles):
            for r in cover_rectangles(self.classes[t] == STATION_1):
                out.append(Rect(r.r0 + y * s, r.c0 + x * s, r.r1 + y * s, r.c1 + x * s))
        return out

    def trimmed(
        self, result: TiledResult, rng: np.random.Generator
    ) -> tuple[NDArray[np.int64], list[Rect]]:
        """The result's picture and its stations, with the stations and coffee machines beyond
        the constraints' maxima turned to floor: those of the smallest groups (touching ones)
        first, so that rows stay and lone stations go; ties in a seeded random order."""
        picture = self.picture(result)
        stations = _drop_extra(
            picture, self.stations(result), self.constraints.stations_per_type[1] * 8, rng
        )
        coffees = cover_rectangles(picture == COFFEE)
        _drop_extra(picture, coffees, self.constraints.coffee_machines[1], rng)
        return picture, stations

    def attempt(self, seed: int) -> tuple[NDArray[np.int64] | None, Regions | None, Check]:
        """One try: WFC with ``seed``, typing, checks. Returns the picture when accepted."""
        p = self.params
        rng = np.random.default_rng(seed)
        gate_at = int(rng.integers(1, p.tiles_x - p.gate_tiles))
        try:
            result = self.model.run(seed=seed, max_attempts=1, fixed=self.allowed(gate_at))
        except WFCContradiction as exc:
            return None, None, Check("wfc_contradiction", str(exc))
        picture, stations = self.trimmed(result, rng)
        lo = self.constraints.stations_per_type[0]
        if len(stations) < 8 * lo:
            return None, None, Check("station_count", f"{len(stations)} stations, need {8 * lo}")
        typed = assign_types(picture, stations, rng)
        regions = extract_regions(typed, self.tileset.tile_size)
        if sorted(r for r, _ in regions.stations) != sorted(stations):
            return None, None, Check("ambiguous_stations", "typed stations merged with neighbours")
        check = check_layout(typed, regions, self.constraints, p.cell_m)
        if check.ok:
            check = self.structure(typed, check)
        return (typed, regions, check) if check.ok else (None, None, check)

    def structure(self, picture: NDArray[np.int64], check: Check) -> Check:
        """``check`` unless a room has no door or a station's access point is off the aisles
        of at least ``min_aisle_m`` that lead to the gate."""
        p = self.params
        rooms = find_rooms(picture, p.cell_m, p.door_max_m, p.min_room_m2)
        if rooms.closed:
            return Check("closed_room", f"{rooms.closed} room(s) without a door")
        aisles = aisle_area(picture, p.cell_m, p.min_aisle_m)
        off = [r for r, a in check.access.items() if not aisles[a.row, a.col]]
        if off:
            return Check(
                "aisle_access",
                f"{len(off)} station(s) not on an aisle of {p.min_aisle_m} m to the gate",
            )
        return check

    def generate(self, first_seed: int) -> Generated:
        """The first accepted layout from seeds ``first_seed, first_seed + 1, …``.

        Raises:
            LayoutGenerationError: after ``max_attempts`` rejected seeds, with the reasons.
        """
        return first_accepted(self.attempt, first_seed, self.params.max_attempts)


def _drop_extra(
    picture: NDArray[np.int64], rects: list[Rect], keep: int, rng: np.random.Generator
) -> list[Rect]:
    """Turn all but ``keep`` of ``rects`` to floor in ``picture`` (in place), the members of
    the smallest groups of touching rectangles first (ties: seeded random); returns the kept
    ones in their order."""
    size = _group_sizes(rects)
    noise = rng.permutation(len(rects))
    order = sorted(range(len(rects)), key=lambda i: (size[i], noise[i]))
    drop = set(order[: max(len(rects) - keep, 0)])
    for i in drop:
        rr, cc = rects[i].cells()
        picture[rr, cc] = FLOOR
    return [r for i, r in enumerate(rects) if i not in drop]


def _group_sizes(rects: list[Rect]) -> list[int]:
    """For every rectangle, how many rectangles its group of touching ones holds."""
    group = list(range(len(rects)))

    def root(i: int) -> int:
        while group[i] != i:
            group[i] = group[group[i]]
            i = group[i]
        return i

    for i, a in enumerate(rects):
        for j in range(i):
            if _touching(a, rects[j]):
                group[root(i)] = root(j)
    roots = [root(i) for i in range(len(rects))]
    return [roots.count(r) for r in roots]


def _touching(a: Rect, b: Rect) -> bool:
    """Whether two rectangles share an edge or overlap."""
    return (
        a.r0 <= b.r1
        and b.r0 <= a.r1
        and a.c0 <= b.c1
        and b.c0 <= a.c1
        and not ((a.r0 == b.r1 or b.r0 == a.r1) and (a.c0 == b.c1 or b.c0 == a.c1))
    )


def assign_types(
    picture: NDArray[np.int64], stations: list[Rect], rng: np.random.Generator
) -> NDArray[np.int64]:
    """Paint the stations with types 1–8: in a seeded order, each the least used type (then
    the lowest) that no touching station already has."""
    out = picture.copy()
    types: dict[int, int] = {}
    used: Counter[int] = Counter()
    for idx in rng.permutation(len(stations)).tolist():
        taken = {types[j] for j in types if _touching(stations[idx], stations[j])}
        k = min((k for k in range(1, 9) if k not in taken), key=lambda k: (used[k], k))
        types[idx] = k
        used[k] += 1
        rr, cc = stations[idx].cells()
        out[rr, cc] = station_class(k)
    return out
