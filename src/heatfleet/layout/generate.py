"""Factory layouts by WFC (workflow step 3): sample → WFC at tile scale → typed picture → checks.

WFC runs on *tiles* (``tile_cells`` × ``tile_cells`` cells) with the outer wall ring, a gate in
the top side and a floor apron behind it as fixed cells. Station colours of the sample are merged
into one class for WFC, which decides where station blocks go; the constraint step then cuts them
into stations, gives them types 1–8 in turn (seeded), so each type gets its share, and checks the
layout (:mod:`heatfleet.layout.constraints`). A layout breaking any constraint, or a WFC
contradiction, is rejected and the next seed is tried, at most ``max_attempts`` times.

:func:`wfc_picture` runs the same overlapping model on any sample picture (``heatfleet wfc``).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from heatfleet.errors import InputError
from heatfleet.layout.constraints import Check, Constraints, check_layout
from heatfleet.layout.picture import (
    FLOOR,
    GATE,
    STATION_1,
    WALL,
    is_station,
    read_indexed,
    station_class,
    write_indexed,
)
from heatfleet.layout.regions import Regions, extract_regions
from heatfleet.layout.wfc import (
    Heuristic,
    OverlappingWFC,
    WFCContradiction,
    WFCError,
    WFCResult,
)


class LayoutGenerationError(RuntimeError):
    """No layout met the constraints within the attempt budget (the message lists why)."""


@dataclass(frozen=True)
class GeneratorParams:
    """How layouts are generated.

    Attributes:
        width_cells, height_cells: picture size in cells (multiples of ``tile_cells``).
        cell_m: cell size (m).
        tile_cells: cells per WFC tile side.
        n: WFC pattern size.
        symmetry: WFC symmetry (1, 2, 4, 8).
        heuristic: WFC heuristic.
        gate_tiles: gate width in tiles.
        max_station_cells: longest working station (cells); longer blocks are split.
        max_attempts: seeds tried per accepted layout.
    """

    width_cells: int = 100
    height_cells: int = 100
    cell_m: float = 1.0
    tile_cells: int = 2
    n: int = 3
    symmetry: int = 8
    heuristic: Heuristic = "entropy"
    gate_tiles: int = 5
    max_station_cells: int = 6
    max_attempts: int = 200

    def __post_init__(self) -> None:
        for name in (
            "width_cells",
            "height_cells",
            "tile_cells",
            "gate_tiles",
            "max_station_cells",
            "max_attempts",
        ):
            if getattr(self, name) <= 0:
                raise ValueError(f"generator.{name} must be > 0, got {getattr(self, name)}")
        for name in ("width_cells", "height_cells"):
            if getattr(self, name) % self.tile_cells:
                raise ValueError(
                    f"generator.{name} ({getattr(self, name)}) must be a multiple of tile_cells "
                    f"({self.tile_cells})"
                )
        if self.gate_tiles + 4 > self.width_cells // self.tile_cells:
            raise ValueError(f"generator.gate_tiles={self.gate_tiles} does not fit the top wall")


@dataclass
class Generated:
    """An accepted layout picture and how it was found.

    Attributes:
        picture: classes ``[height_cells, width_cells]`` (row 0 at the top), stations typed.
        regions: its rectangles.
        check: the passed check (with access points).
        seed: the seed that produced it.
        attempts: seeds tried for it.
        rejections: why the other seeds were rejected.
    """

    picture: NDArray[np.int64]
    regions: Regions
    check: Check
    seed: int
    attempts: int
    rejections: Counter[str] = field(default_factory=Counter)


def wfc_sample(sample: NDArray[np.integer]) -> NDArray[np.int64]:
    """The sample as WFC sees it: all station types merged into type 1."""
    s = np.asarray(sample, dtype=np.int64)
    return np.where(is_station(s), STATION_1, s)


def fixed_tiles(tw: int, th: int, gate_tiles: int, gate_at: int) -> NDArray[np.int64]:
    """Fixed tiles ``[th, tw]``: the outer wall ring, the gate in the top side from column
    ``gate_at``, and two rows of floor behind it; -1 elsewhere."""
    fixed = np.full((th, tw), -1, dtype=np.int64)
    fixed[0, :] = fixed[-1, :] = WALL
    fixed[:, 0] = fixed[:, -1] = WALL
    fixed[0:3, gate_at - 1 : gate_at + gate_tiles + 1] = FLOOR  # the opening and its apron
    fixed[0, gate_at - 1] = fixed[0, gate_at + gate_tiles] = WALL
    return fixed


def assign_types(
    picture: NDArray[np.int64], regions: Regions, rng: np.random.Generator
) -> NDArray[np.int64]:
    """Paint the station rectangles with types 1–8 in turn, in a seeded random order."""
    out = picture.copy()
    order = rng.permutation(len(regions.stations))
    for k, idx in enumerate(order):
        rr, cc = regions.stations[idx][0].cells()
        out[rr, cc] = station_class(k % 8 + 1)
    return out


class LayoutGenerator:
    """Generates accepted layout pictures from one sample."""

    def __init__(
        self, sample: NDArray[np.integer], params: GeneratorParams, constraints: Constraints
    ):
        self.params = params
        self.constraints = constraints
        self.tw = params.width_cells // params.tile_cells
        self.th = params.height_cells // params.tile_cells
        self.model = OverlappingWFC(
            wfc_sample(sample),
            n=params.n,
            width=self.tw,
            height=self.th,
            periodic_input=True,
            periodic=False,
            symmetry=params.symmetry,
            heuristic=params.heuristic,
        )
        total = 8 * constraints.stations_per_type[0]
        if total * params.max_station_cells * 2 > params.width_cells * params.height_cells:
            raise ValueError(
                f"constraints.stations_per_type asks for at least {total} stations, more than the "
                f"{params.width_cells}×{params.height_cells} floor can hold"
            )

    def attempt(self, seed: int) -> tuple[NDArray[np.int64] | None, Regions | None, Check]:
        """One try: WFC with ``seed``, typing, checks. Returns the picture when accepted."""
        p = self.params
        rng = np.random.default_rng(seed)
        gate_at = int(rng.integers(p.n, self.tw - p.gate_tiles - p.n + 1))  # no corner in a window
        fixed = fixed_tiles(self.tw, self.th, p.gate_tiles, gate_at)
        try:
            result = self.model.run(seed=seed, max_attempts=1, fixed=fixed)
        except WFCContradiction as exc:
            return None, None, Check("wfc_contradiction", str(exc))
        tiles = result.image
        tiles[0, gate_at : gate_at + p.gate_tiles] = GATE  # the opening of the outer wall
        cells = np.kron(tiles, np.ones((p.tile_cells, p.tile_cells), dtype=np.int64))
        merged = extract_regions(cells, p.max_station_cells)
        lo, hi = self.constraints.stations_per_type
        n = len(merged.stations)
        if not 8 * lo <= n <= 8 * hi:
            return (
                None,
                None,
                Check("station_count", f"{n} station blocks, need {8 * lo}..{8 * hi}"),
            )
        typed = assign_types(cells, merged, rng)
        regions = extract_regions(typed, p.max_station_cells)
        if sorted(r for r, _ in regions.stations) != sorted(r for r, _ in merged.stations):
            return None, None, Check("ambiguous_stations", "typed stations merged with neighbours")
        check = check_layout(typed, regions, self.constraints, p.cell_m)
        return (typed, regions, check) if check.ok else (None, None, check)

    def generate(self, first_seed: int) -> Generated:
        """The first accepted layout from seeds ``first_seed, first_seed + 1, …``.

        Raises:
            LayoutGenerationError: after ``max_attempts`` rejected seeds, with the reasons.
        """
        return first_accepted(self.attempt, first_seed, self.params.max_attempts)


Attempter = Callable[[int], tuple[NDArray[np.int64] | None, Regions | None, Check]]
"""One try of a generator: a seed in, the typed picture and its regions out when accepted
(else ``None``), with the check that decided."""


def first_accepted(attempt: Attempter, first_seed: int, max_attempts: int) -> Generated:
    """The first layout ``attempt`` accepts from seeds ``first_seed, first_seed + 1, …``.

    Raises:
        LayoutGenerationError: after ``max_attempts`` rejected seeds, with the reasons.
    """
    rejections: Counter[str] = Counter()
    last = ""
    for k in range(max_attempts):
        picture, regions, check = attempt(first_seed + k)
        if picture is not None and regions is not None:
            return Generated(picture, regions, check, first_seed + k, k + 1, rejections)
        rejections[check.reason] += 1
        last = check.detail
    reasons = ", ".join(f"{r}: {c}" for r, c in rejections.most_common())
    raise LayoutGenerationError(
        f"no layout met the constraints in {max_attempts} attempts from seed "
        f"{first_seed} ({reasons}; last: {last})"
    )


@dataclass(frozen=True)
class PictureWFC:
    """WFC on a sample picture: the overlapping model's parameters (see
    :class:`heatfleet.layout.wfc.OverlappingWFC`), the first seed, how many seeds to try and
    the most observations an attempt makes (-1: no limit)."""

    n: int = 3
    width: int = 48
    height: int = 48
    periodic: bool = False
    periodic_input: bool = True
    symmetry: int = 8
    ground: bool = False
    heuristic: Heuristic = "entropy"
    seed: int = 0
    max_attempts: int = 10
    limit: int = -1


def wfc_picture(
    sample: str | Path, out: str | Path, wfc: PictureWFC, scale: int = 1
) -> tuple[int, WFCResult]:
    """Run WFC on the picture ``sample`` (any colours) and write what it makes to ``out`` as
    a PNG of ``scale`` pixels a cell (cells the step limit left undecided grey).

    Returns:
        The number of patterns of the sample and the run's result.

    Raises:
        InputError: naming the sample when WFC refuses the parameters for it.
        WFCContradiction: when every attempt contradicted.
    """
    indices, colours = read_indexed(sample)
    try:
        model = OverlappingWFC(
            indices,
            n=wfc.n,
            width=wfc.width,
            height=wfc.height,
            periodic_input=wfc.periodic_input,
            periodic=wfc.periodic,
            symmetry=wfc.symmetry,
            ground=wfc.ground,
            heuristic=wfc.heuristic,
        )
        result = model.run(seed=wfc.seed, max_attempts=wfc.max_attempts, limit=wfc.limit)
    except WFCError as exc:
        raise InputError(sample, str(exc)) from None
    write_indexed(out, result.image, colours, scale)
    return model.patterns.count, result
