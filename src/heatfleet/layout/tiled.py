"""Wave Function Collapse, simple tiled model (Gumin 2016), on the overlapping model's solver.

A *tileset* (mxgmn's XML format) lists square tiles, each with a symmetry class, and which tile
may sit to the left of which. The classes say how many distinct orientations a tile has under
the eight symmetries of the square and how rotating (generator ``a``) and reflecting (generator
``b``) permute them::

    X 1 (all symmetries)   L 4 (a corner)   T 4 (a T-junction)   I 2 (a line)
    \\ 2 (a diagonal)       F 8 (no symmetry)

Orientation ``k`` of a tile maps under the eight actions ``[1, a, aa, aaa, b, ba, baa, baaa]``
(apply the ``a``'s first) as in the reference. Orientation pictures follow the same convention:
orientations 1–3 are the previous one turned 90° counter-clockwise (:func:`numpy.rot90`),
orientations 4–7 (class F) the left–right mirror of orientation ``k - 4``; a ``unique`` tileset
draws every orientation in its own picture ``<tile> <k>.png`` instead.

One rule ``<neighbor left="A i" right="B j"/>`` (``i``, ``j`` orientation indices, default 0)
says orientation ``A i`` may sit directly left of ``B j``. It stands for the eight images of
that pair under the symmetries of the square: the four that keep it horizontal (identity,
vertical mirror ``baa``, horizontal mirror ``b``, half turn ``aa``) and, turning it a quarter
counter-clockwise (``a``: the left tile goes below, the right one above), the four vertical
ones. The output is a wave of ``width × height`` cells (row 0 at the top) over the ``T``
orientations, solved by :func:`heatfleet.layout.wfc.solve` in the directions
``DX = [-1, 0, 1, 0]``, ``DY = [0, 1, 0, -1]``.
"""

from __future__ import annotations

import math
import xml.sax
from dataclasses import dataclass, field
from pathlib import Path

import defusedxml
import defusedxml.sax
import numpy as np
from numpy.typing import NDArray
from PIL import Image, UnidentifiedImageError

from heatfleet.errors import InputError
from heatfleet.io import atomic_path
from heatfleet.layout.wfc import (
    HEURISTICS,
    Heuristic,
    Rules,
    Tries,
    WFCError,
    solve_with_retries,
    wlogw,
)

SYMMETRY_CLASSES: dict[str, tuple[tuple[int, ...], tuple[int, ...]]] = {
    "X": ((0,), (0,)),
    "L": ((1, 2, 3, 0), (1, 0, 3, 2)),
    "T": ((1, 2, 3, 0), (0, 3, 2, 1)),
    "I": ((1, 0), (0, 1)),
    "\\": ((1, 0), (1, 0)),
    "F": ((1, 2, 3, 0, 7, 4, 5, 6), (4, 5, 6, 7, 0, 1, 2, 3)),
}
"""Symmetry class → ``(a, b)``: the orientation each orientation becomes when turned 90°
counter-clockwise (``a``) and when mirrored left–right (``b``); their length is the class's
number of orientations."""

UNDECIDED_GREY = 128
"""Grey level :meth:`Tileset.render` paints cells the step limit left undecided."""

_CHILDREN: dict[str, frozenset[str]] = {
    "set": frozenset({"tiles", "neighbors", "subsets"}),
    "tiles": frozenset({"tile"}),
    "neighbors": frozenset({"neighbor"}),
    "subsets": frozenset({"subset"}),
    "subset": frozenset({"tile"}),
    "tile": frozenset(),
    "neighbor": frozenset(),
}
"""The elements each tileset element may hold."""


class TilesetFormatError(InputError):
    """A tileset XML file or one of its tile pictures is malformed (message: ``file:line:``)."""


def orientation_actions(symmetry: str) -> list[list[int]]:
    """The eight actions on each orientation of a class: ``[k][s]`` is what orientation ``k``
    becomes under action ``s`` of ``[1, a, aa, aaa, b, ba, baa, baaa]`` (``[cardinality, 8]``)."""
    a, b = SYMMETRY_CLASSES[symmetry]
    out = []
    for k in range(len(a)):
        turns = [k, a[k], a[a[k]], a[a[a[k]]]]
        out.append(turns + [b[t] for t in turns])
    return out


@dataclass(frozen=True, eq=False)
class Tileset:
    """The orientations of a tileset with their pictures, weights and neighbour rules.

    Attributes:
        source: the XML file it was read from.
        tiles: tile names in file order (those of the subset only, when one was chosen).
        symmetry: class letter per tile.
        first: index of each tile's orientation 0 (its orientations are consecutive).
        names: ``[T]`` orientation names, ``"<tile> <k>"``.
        action: ``[T, 8]`` the orientation each becomes under the eight actions.
        pictures: ``[T, s, s, 3]`` RGB picture of each orientation (row 0 at the top).
        weights: ``[T]`` the tile's weight for each of its orientations.
        horizontal: ``[T, T]`` ``horizontal[l, r]``: ``l`` may sit directly left of ``r``.
        vertical: ``[T, T]`` ``vertical[u, d]``: ``u`` may sit directly above ``d``.
    """

    source: str
    tiles: tuple[str, ...]
    symmetry: tuple[str, ...]
    first: tuple[int, ...]
    names: tuple[str, ...]
    action: NDArray[np.int64]
    pictures: NDArray[np.uint8]
    weights: NDArray[np.float64]
    horizontal: NDArray[np.bool_]
    vertical: NDArray[np.bool_]

    @property
    def count(self) -> int:
        """Number of orientations ``T``."""
        return len(self.names)

    @property
    def tile_size(self) -> int:
        """Side of a tile picture in pixels."""
        return int(self.pictures.shape[1])

    def index(self, name: str) -> int:
        """The orientation index of ``"<tile>"`` (orientation 0) or ``"<tile> <k>"``."""
        parts = name.split()
        full = " ".join([*parts, "0"] if len(parts) == 1 else parts)
        if full not in self.names:
            raise WFCError(f"no orientation {name!r} in {self.source}")
        return self.names.index(full)

    def render(self, tiles: NDArray[np.integer]) -> NDArray[np.uint8]:
        """Compose orientation indices ``[H, W]`` (-1: undecided, grey) into an RGB picture
        ``[H*s, W*s, 3]``."""
        h, w = tiles.shape
        s = self.tile_size
        grey = np.full((1, s, s, 3), UNDECIDED_GREY, dtype=np.uint8)
        pics = np.concatenate([self.pictures, grey])  # index -1 picks the grey tile
        blocks = pics[np.asarray(tiles, dtype=np.int64)]  # [H, W, s, s, 3]
        return np.ascontiguousarray(blocks.transpose(0, 2, 1, 3, 4).reshape(h * s, w * s, 3))

    def sheet(self, gap: int = 1) -> NDArray[np.uint8]:
        """Every tile's first orientation side by side, ``gap`` white pixels apart, on rows of
        at most 8 tiles (RGB ``[rows * (s + gap), 8 * (s + gap), 3]``)."""
        s = self.tile_size + gap
        rows = -(-len(self.first) // 8)
        out = np.full((rows * s, min(len(self.first), 8) * s, 3), 255, dtype=np.uint8)
        for k, t in enumerate(self.first):
            y, x = (k // 8) * s, (k % 8) * s
            out[y : y + self.tile_size, x : x + self.tile_size] = self.pictures[t]
        return out

    def tile_names(self, tiles: NDArray[np.integer]) -> list[list[str | None]]:
        """Orientation names of indices ``[H, W]`` row by row (``None`` where undecided)."""
        return [[self.names[t] if t >= 0 else None for t in row.tolist()] for row in tiles]


def allowed_pairs(tileset: Tileset) -> tuple[list[tuple[int, int]], list[tuple[int, int]]]:
    """The allowed ``(left, right)`` and ``(up, down)`` orientation pairs, sorted."""
    h = [(int(a), int(b)) for a, b in np.argwhere(tileset.horizontal)]
    v = [(int(a), int(b)) for a, b in np.argwhere(tileset.vertical)]
    return h, v


def propagator(tileset: Tileset) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The solver's CSR ``(prop_start [4, T+1], prop_data)``: ``prop_data[prop_start[d, t] :
    prop_start[d, t+1]]`` are the orientations allowed at ``(x+DX[d], y+DY[d])`` next to
    orientation ``t`` at ``(x, y)``."""
    h, v = tileset.horizontal, tileset.vertical
    mats = (h.T, v, h, v.T)  # left of t, below t, right of t, above t
    t_count = tileset.count
    starts = np.zeros((4, t_count + 1), dtype=np.int64)
    data: list[NDArray[np.int64]] = []
    offset = 0
    for d, mat in enumerate(mats):
        for t in range(t_count):
            ok = np.flatnonzero(mat[t]).astype(np.int64)
            data.append(ok)
            starts[d, t] = offset
            offset += ok.size
        starts[d, t_count] = offset
    return starts, np.concatenate([*data, np.zeros(0, dtype=np.int64)])


# --- reading ------------------------------------------------------------------------------------


@dataclass
class _Node:
    """An XML element with its attributes, start line and child elements."""

    tag: str
    attrs: dict[str, str]
    line: int
    children: list[_Node] = field(default_factory=list)

    def only(self, source: str, tag: str) -> _Node | None:
        """The single child element ``tag``, or ``None``; two of them is an error."""
        found = [c for c in self.children if c.tag == tag]
        if len(found) > 1:
            raise TilesetFormatError(
                source, f"more than one <{tag}> in <{self.tag}>", found[1].line
            )
        return found[0] if found else None


class _TreeBuilder(xml.sax.ContentHandler):
    """Builds the :class:`_Node` tree, refusing elements a tileset does not hold."""

    def __init__(self, source: str) -> None:
        super().__init__()
        self.source = source
        self.locator: xml.sax.xmlreader.Locator | None = None
        self.stack: list[_Node] = []
        self.root: _Node | None = None

    def setDocumentLocator(self, locator: xml.sax.xmlreader.Locator) -> None:
        self.locator = locator

    def startElement(self, name: str, attrs: xml.sax.xmlreader.AttributesImpl) -> None:
        line = (self.locator.getLineNumber() if self.locator else None) or 0
        node = _Node(name, {k: attrs[k] for k in attrs.getNames()}, line)
        if not self.stack:
            if name != "set":
                raise TilesetFormatError(
                    self.source, f"root element must be <set>, got <{name}>", line
                )
            self.root = node
        else:
            parent = self.stack[-1]
            if name not in _CHILDREN[parent.tag]:
                allowed = ", ".join(f"<{c}>" for c in sorted(_CHILDREN[parent.tag])) or "nothing"
                raise TilesetFormatError(
                    self.source, f"unexpected <{name}> in <{parent.tag}> (holds {allowed})", line
                )
            parent.children.append(node)
        self.stack.append(node)

    def endElement(self, name: str) -> None:
        self.stack.pop()


def _parse_xml(path: Path) -> _Node:
    """The tileset file's element tree (defusedxml: no entities, no external references)."""
    source = str(path)
    handler = _TreeBuilder(source)
    try:
        defusedxml.sax.parseString(
            path.read_bytes(), handler, forbid_dtd=False, forbid_entities=True
        )
    except defusedxml.DefusedXmlException as exc:
        raise TilesetFormatError(source, f"forbidden XML construct: {exc}") from exc
    except xml.sax.SAXParseException as exc:
        raise TilesetFormatError(
            source, f"malformed XML: {exc.getMessage()}", exc.getLineNumber()
        ) from exc
    if handler.root is None:
        raise TilesetFormatError(source, "empty document; expected <set>")
    return handler.root


@dataclass(frozen=True)
class _TileSpec:
    """One ``<tile>`` of the file."""

    name: str
    symmetry: str
    weight: float
    line: int


def _bool_attr(source: str, node: _Node, key: str) -> bool:
    text = node.attrs.get(key, "False")
    if text.lower() not in ("true", "false"):
        raise TilesetFormatError(source, f"{key} must be True or False, got {text!r}", node.line)
    return text.lower() == "true"


def _tile_spec(source: str, node: _Node, seen: dict[str, int]) -> _TileSpec:
    """Check one ``<tile name symmetry weight/>``; ``seen``: names so far → their lines."""
    name = node.attrs.get("name")
    if not name or any(ch.isspace() for ch in name):
        raise TilesetFormatError(
            source, f"<tile> needs a name without spaces, got {name!r}", node.line
        )
    if name in seen:
        raise TilesetFormatError(
            source, f"tile {name!r} is listed twice (first on line {seen[name]})", node.line
        )
    sym = node.attrs.get("symmetry", "X")
    if sym not in SYMMETRY_CLASSES:
        raise TilesetFormatError(
            source,
            f"tile {name!r}: symmetry must be one of {' '.join(SYMMETRY_CLASSES)}, got {sym!r}",
            node.line,
        )
    text = node.attrs.get("weight", "1.0")
    try:
        weight = float(text)
    except ValueError:
        weight = math.nan
    if not (math.isfinite(weight) and weight > 0):
        raise TilesetFormatError(
            source, f"tile {name!r}: weight must be a positive number, got {text!r}", node.line
        )
    return _TileSpec(name, sym, weight, node.line)


def _tile_specs(source: str, root: _Node) -> list[_TileSpec]:
    """Every ``<tile>`` of ``<tiles>``, in file order (at least one)."""
    tiles = root.only(source, "tiles")
    if tiles is None or not tiles.children:
        raise TilesetFormatError(source, "the tileset has no <tiles><tile/></tiles>", root.line)
    seen: dict[str, int] = {}
    specs = []
    for node in tiles.children:
        spec = _tile_spec(source, node, seen)
        seen[spec.name] = spec.line
        specs.append(spec)
    return specs


def _subset_names(source: str, root: _Node, subset: str, known: set[str]) -> set[str]:
    """The tile names of ``<subset name=subset>`` (each a known tile, at least one)."""
    subsets = root.only(source, "subsets")
    nodes = [] if subsets is None else subsets.children
    chosen = [n for n in nodes if n.attrs.get("name") == subset]
    if not chosen:
        have = ", ".join(repr(n.attrs.get("name")) for n in nodes) or "none"
        line = root.line if subsets is None else subsets.line
        raise TilesetFormatError(source, f"no subset {subset!r} (subsets: {have})", line)
    names = set()
    for tile in chosen[0].children:
        name = tile.attrs.get("name")
        if name not in known:
            raise TilesetFormatError(
                source, f"subset {subset!r} names unknown tile {name!r}", tile.line
            )
        names.add(name)
    if not names:
        raise TilesetFormatError(source, f"subset {subset!r} has no tiles", chosen[0].line)
    return names


def _load_picture(source: str, line: int, file: Path) -> NDArray[np.uint8]:
    """A square tile picture as RGB ``[s, s, 3]``."""
    try:
        with Image.open(file) as im:
            pic = np.asarray(im.convert("RGB"), dtype=np.uint8)
    except FileNotFoundError:
        raise TilesetFormatError(source, f"missing tile picture {file}", line) from None
    except (OSError, UnidentifiedImageError) as exc:
        raise TilesetFormatError(source, f"cannot read tile picture {file}: {exc}", line) from exc
    if pic.shape[0] != pic.shape[1]:
        raise TilesetFormatError(
            source, f"tile picture {file} is {pic.shape[1]}×{pic.shape[0]}, not square", line
        )
    return pic


def _tile_pictures(
    source: str, directory: Path, spec: _TileSpec, unique: bool
) -> list[NDArray[np.uint8]]:
    """The pictures ``[s, s, 3]`` of one tile's orientations, read or turned and mirrored."""
    count = len(SYMMETRY_CLASSES[spec.symmetry][0])
    if unique:
        return [
            _load_picture(source, spec.line, directory / f"{spec.name} {k}.png")
            for k in range(count)
        ]
    pics = [_load_picture(source, spec.line, directory / f"{spec.name}.png")]
    for k in range(1, count):
        pics.append(np.rot90(pics[k - 1]) if k < 4 else pics[k - 4][:, ::-1])
    return [np.ascontiguousarray(p) for p in pics]


def _pictures(
    source: str, directory: Path, specs: list[_TileSpec], unique: bool, size: int | None
) -> NDArray[np.uint8]:
    """Every orientation's picture ``[T, s, s, 3]``, all of one size (``size`` when given)."""
    out: list[NDArray[np.uint8]] = []
    for spec in specs:
        for pic in _tile_pictures(source, directory, spec, unique):
            want = size if size is not None else (out[0].shape[0] if out else pic.shape[0])
            if pic.shape[0] != want:
                raise TilesetFormatError(
                    source,
                    f"tile {spec.name!r} is {pic.shape[0]} pixels wide, the tileset's tiles {want}",
                    spec.line,
                )
            out.append(pic)
    return np.stack(out)


def _orientation_ref(
    source: str, node: _Node, key: str, first: dict[str, tuple[int, str]]
) -> tuple[str, int]:
    """Tile name and global orientation index of a rule's ``"<tile> [k]"``; ``first``: every
    tile of the file → (its orientation 0's index, its class)."""
    text = node.attrs.get(key)
    parts = (text or "").split()
    if len(parts) not in (1, 2):
        raise TilesetFormatError(
            source, f"<neighbor> {key} must be '<tile>' or '<tile> <k>', got {text!r}", node.line
        )
    name = parts[0]
    if name not in first:
        raise TilesetFormatError(source, f"<neighbor> {key}: unknown tile {name!r}", node.line)
    start, sym = first[name]
    count = len(SYMMETRY_CLASSES[sym][0])
    k = 0
    if len(parts) == 2:
        k = int(parts[1]) if parts[1].isdigit() else -1
    if not 0 <= k < count:
        raise TilesetFormatError(
            source,
            f"<neighbor> {key}: orientation {parts[1]!r} of {name!r} (class {sym}) must be "
            f"0..{count - 1}",
            node.line,
        )
    return name, start + k


def _add_rule(
    action: NDArray[np.int64], h: NDArray[np.bool_], v: NDArray[np.bool_], left: int, right: int
) -> None:
    """Set the eight images of "``left`` sits left of ``right``" in ``h``/``v`` ``[T, T]``."""
    lt, rt = action[left], action[right]
    h[lt[0], rt[0]] = h[lt[6], rt[6]] = h[rt[4], lt[4]] = h[rt[2], lt[2]] = True
    dn, up = action[lt[1]], action[rt[1]]  # turned a quarter: the left tile goes below
    v[up[0], dn[0]] = v[dn[6], up[6]] = v[up[4], dn[4]] = v[dn[2], up[2]] = True


def _rules(
    source: str,
    root: _Node,
    specs: list[_TileSpec],
    keep: list[_TileSpec],
    action: NDArray[np.int64],
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """``(horizontal, vertical)`` ``[T, T]`` over the kept tiles' orientations; every rule is
    checked against all tiles of the file, rules naming a tile outside ``keep`` are dropped."""
    every: dict[str, tuple[int, str]] = {}
    offset = 0
    for spec in specs:
        every[spec.name] = (offset, spec.symmetry)
        offset += len(SYMMETRY_CLASSES[spec.symmetry][0])
    kept: dict[str, int] = {}
    offset = 0
    for spec in keep:
        kept[spec.name] = offset - every[spec.name][0]  # file index → kept index shift
        offset += len(SYMMETRY_CLASSES[spec.symmetry][0])
    h = np.zeros((offset, offset), dtype=np.bool_)
    v = np.zeros_like(h)
    neighbors = root.only(source, "neighbors")
    for node in [] if neighbors is None else neighbors.children:
        (ln, lk), (rn, rk) = (_orientation_ref(source, node, k, every) for k in ("left", "right"))
        if ln in kept and rn in kept:
            _add_rule(action, h, v, lk + kept[ln], rk + kept[rn])
    return h, v


def _orientations(specs: list[_TileSpec]) -> tuple[list[int], list[str], NDArray[np.int64]]:
    """Each tile's first orientation index, the orientation names ``[T]`` and actions
    ``[T, 8]``."""
    first: list[int] = []
    names: list[str] = []
    rows: list[list[int]] = []
    for spec in specs:
        first.append(len(names))
        for k, row in enumerate(orientation_actions(spec.symmetry)):
            names.append(f"{spec.name} {k}")
            rows.append([first[-1] + t for t in row])
    return first, names, np.asarray(rows, dtype=np.int64).reshape(-1, 8)


def _size_attr(source: str, root: _Node) -> int | None:
    text = root.attrs.get("size")
    if text is None:
        return None
    if not text.strip().isdigit() or int(text) <= 0:
        raise TilesetFormatError(
            source, f"size must be a positive integer, got {text!r}", root.line
        )
    return int(text)


def read_tileset(path: str | Path, subset: str | None = None) -> Tileset:
    """Read a simple-tiled-model tileset: ``<name>.xml`` with pictures in ``<name>/``.

    Args:
        path: the XML file.
        subset: a ``<subset>`` name: keep only its tiles (all their orientations) and the rules
            between them.

    Raises:
        TilesetFormatError: naming the file and line for malformed XML, unexpected elements,
            bad tile names, symmetry letters or weights, unknown tiles or orientation indices in
            rules or subsets, an unknown subset, missing, unreadable, non-square or differently
            sized pictures, or a tileset without tiles.
    """
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise TilesetFormatError(source, "no such tileset file")
    root = _parse_xml(path)
    unique = _bool_attr(source, root, "unique")
    size = _size_attr(source, root)
    specs = _tile_specs(source, root)
    keep = specs
    if subset is not None:
        names = _subset_names(source, root, subset, {s.name for s in specs})
        keep = [s for s in specs if s.name in names]
    first, orientation_names, action = _orientations(keep)
    pictures = _pictures(source, path.with_suffix(""), keep, unique, size)
    h, v = _rules(source, root, specs, keep, action)
    weights = [s.weight for s in keep for _ in SYMMETRY_CLASSES[s.symmetry][0]]
    return Tileset(
        source,
        tuple(s.name for s in keep),
        tuple(s.symmetry for s in keep),
        tuple(first),
        tuple(orientation_names),
        action,
        pictures,
        np.asarray(weights, dtype=np.float64),
        h,
        v,
    )


# --- the model ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class TiledResult:
    """A generated tiling.

    Attributes:
        tiles: orientation indices ``[height, width]`` (row 0 at the top); -1 where the step
            limit left a cell undecided.
        complete: whether every cell was decided.
        seed: the seed of the attempt that succeeded.
        attempts: attempts made (1 + contradictions).
        steps: observations of the successful attempt.
    """

    tiles: NDArray[np.int64]
    complete: bool
    seed: int
    attempts: int
    steps: int


class SimpleTiledWFC:
    """The simple tiled model for one tileset and output size; :meth:`run` makes tilings.

    A non-periodic output stops at its border: an orientation needs an allowed neighbour only
    on the sides where the output has a cell. Before the first observation every cell bans the
    orientations that have no allowed neighbour at all on such a side.
    """

    def __init__(
        self,
        tileset: Tileset,
        width: int = 20,
        height: int = 20,
        periodic: bool = False,
        heuristic: Heuristic = "entropy",
    ) -> None:
        for name, value in (("width", width), ("height", height)):
            if not isinstance(value, int) or value <= 0:
                raise WFCError(f"{name} must be a positive integer, got {value!r}")
        if heuristic not in HEURISTICS:
            raise WFCError(f"heuristic must be one of {', '.join(HEURISTICS)}, got {heuristic!r}")
        if tileset.count == 0:
            raise WFCError(f"tileset {tileset.source} has no tiles")
        self.tileset = tileset
        self.width = width
        self.height = height
        self.periodic = periodic
        self.heuristic = heuristic
        self.prop_start, self.prop_data = propagator(tileset)

    def _unsupported(self) -> NDArray[np.bool_]:
        """``[cells, T]`` orientations that lack any allowed neighbour on a side where the
        output has a cell (the solver's counts only ban what loses its last support)."""
        w, h = self.width, self.height
        cell = np.arange(w * h)
        x, y = cell % w, cell // w
        sides = [x > 0, y < h - 1, x < w - 1, y > 0]  # the directions DX, DY
        none = self.prop_start[:, 1:] == self.prop_start[:, :-1]  # [4, T]
        out = np.zeros((w * h, self.tileset.count), dtype=np.bool_)
        for d in range(4):
            has = np.ones_like(sides[d]) if self.periodic else sides[d]
            out |= has[:, None] & none[d][None, :]
        return out

    def _initial_wave(self, fixed: NDArray[np.bool_] | None) -> NDArray[np.bool_]:
        """``[cells, T]`` the orientations allowed before the first observation."""
        shape = (self.height, self.width, self.tileset.count)
        wave = np.ones((self.width * self.height, shape[2]), dtype=np.bool_)
        if fixed is not None:
            mask = np.asarray(fixed)
            if mask.dtype != np.bool_ or mask.shape != shape:
                raise WFCError(
                    f"fixed must be a boolean mask of shape {shape}, got {mask.dtype} {mask.shape}"
                )
            wave &= mask.reshape(-1, shape[2])
            empty = np.flatnonzero(~wave.any(axis=1))
            if empty.size:
                i = int(empty[0])
                raise WFCError(
                    f"fixed allows no orientation at cell ({i % self.width}, {i // self.width})"
                )
        return wave & ~self._unsupported()

    def run(
        self,
        seed: int = 0,
        max_attempts: int = 10,
        limit: int = -1,
        fixed: NDArray[np.bool_] | None = None,
    ) -> TiledResult:
        """Generate a tiling, retrying with seeds ``seed, seed+1, …`` after contradictions.

        Args:
            seed: the first attempt's seed.
            max_attempts: how many seeds to try (>= 1).
            limit: most observations per attempt (-1: until done).
            fixed: allowed orientations per cell ``[height, width, T]`` (bool), applied before
                the first observation; to fix a cell to orientation ``k`` allow only ``k``
                there (:meth:`Tileset.index` finds ``k`` by name).

        Raises:
            WFCContradiction: when all ``max_attempts`` attempts contradicted.
            WFCError: for bad parameters or a fixed cell that allows no orientation.
        """
        if max_attempts < 1:
            raise WFCError(f"max_attempts must be >= 1, got {max_attempts}")
        start = self._initial_wave(fixed)
        weights = self.tileset.weights
        rules = Rules(
            weights,
            wlogw(weights),
            self.prop_start,
            self.prop_data,
            self.width,
            self.height,
            self.periodic,
        )
        tries = Tries(seed, max_attempts, limit, self.heuristic)
        wave, attempt = solve_with_retries(start, rules, tries)
        tiles = np.where(wave.sum(axis=1) == 1, wave.argmax(axis=1), -1)
        shaped = tiles.astype(np.int64).reshape(self.height, self.width)
        return TiledResult(shaped, attempt.complete, attempt.seed, attempt.attempts, attempt.steps)

    def render(self, result: TiledResult) -> NDArray[np.uint8]:
        """The tiling as an RGB picture ``[height*s, width*s, 3]`` (undecided cells grey)."""
        return self.tileset.render(result.tiles)

    def tile_names(self, result: TiledResult) -> list[list[str | None]]:
        """The tiling's orientation names (``"corner 1"``) row by row, ``None`` where undecided."""
        return self.tileset.tile_names(result.tiles)


@dataclass(frozen=True)
class TiledRun:
    """One run of the simple tiled model: output size in tiles, wrapping, heuristic, the first
    seed, how many seeds to try and the most observations an attempt makes (-1: no limit)."""

    width: int = 24
    height: int = 24
    periodic: bool = False
    heuristic: Heuristic = "entropy"
    seed: int = 0
    max_attempts: int = 10
    limit: int = -1


def tiled_picture(
    tileset: str | Path, out: str | Path, run: TiledRun, subset: str | None = None
) -> tuple[int, TiledResult]:
    """Run the simple tiled model on a tileset XML and write the tiling to ``out`` as a PNG
    (one tile picture a tile; cells the step limit left undecided grey).

    Returns:
        The number of orientations and the run's result.

    Raises:
        TilesetFormatError: naming the file and line of a malformed tileset.
        InputError: naming the tileset when the model refuses the parameters.
        WFCContradiction: when every attempt contradicted.
    """
    tiles = read_tileset(tileset, subset)
    try:
        model = SimpleTiledWFC(tiles, run.width, run.height, run.periodic, run.heuristic)
        result = model.run(run.seed, run.max_attempts, run.limit)
    except WFCError as exc:
        raise InputError(tileset, str(exc)) from None
    with atomic_path(out, suffix=".png") as tmp:
        Image.fromarray(model.render(result)).save(tmp, format="PNG")
    return tiles.count, result
