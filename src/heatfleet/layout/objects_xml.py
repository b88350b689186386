"""Objects.xml, the SE-Star simulation config of the STAR deliverable (D5.8 §3.2, Figure 10).

``<SmartObjects>`` holds ``<Object model=… name=… pos="(x,y,z)" scale="(sx,sy,sz)"
yprDegree="(yaw,pitch,roll)"/>`` elements. A box's footprint is ``scale`` x, y turned by yaw
about ``pos``. The reader accepts the STAR file's quirks: a ``meters`` suffix after a tuple,
``-0.00``, comments, unnamed walls and gate, UTF-8 text. It parses with defusedxml (no entity
expansion, no external references) and reports the line of every problem.

Unnamed objects get a label ``<model><k>`` (``wall1``, ``wall2``, … ``gate1``) in file order, so
every object can be listed by name in a heatmap cell.
"""

from __future__ import annotations

import re
import xml.sax
from dataclasses import dataclass, field, replace
from pathlib import Path
from xml.sax.saxutils import quoteattr

import defusedxml
import defusedxml.sax
import numpy as np
from numpy.typing import NDArray

from heatfleet.errors import LayoutFormatError
from heatfleet.grid import GridSpec, box_corners
from heatfleet.io import write_text_atomic

MODELS: dict[str, tuple[str, int]] = {
    "Wall": ("wall", 0),
    "Coffee Machine": ("coffee", 0),
    "Gate": ("gate", 0),
    **{f"WorkingStation{k}": ("station", k) for k in range(1, 9)},
}
"""Known models → ``(kind, station_type)``."""

_NUM = r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*"
_TUPLE = re.compile(rf"^\s*\({_NUM},{_NUM},{_NUM}\)\s*(?:meters)?\s*$")


@dataclass(frozen=True)
class SceneObject:
    """One object of a layout.

    Attributes:
        model: the SE-Star model (``Wall``, ``WorkingStation3``, …).
        name: the name given in the file, or ``None``.
        pos: centre ``(x, y, z)`` in metres.
        scale: size ``(sx, sy, sz)`` in metres (unit default size scaled).
        ypr: ``(yaw, pitch, roll)`` in degrees; only yaw turns the footprint.
        label: the name used in heatmap cells (the name, or ``<model><k>`` when unnamed).
        line: line of the element in its source file (0 when built in code).
    """

    model: str
    name: str | None
    pos: tuple[float, float, float]
    scale: tuple[float, float, float]
    ypr: tuple[float, float, float] = (0.0, 0.0, 0.0)
    label: str = ""
    line: int = field(default=0, compare=False)

    @property
    def kind(self) -> str:
        """``wall``, ``station``, ``coffee`` or ``gate``."""
        return MODELS[self.model][0]

    @property
    def station_type(self) -> int:
        """Station type 1–8, or 0 for other objects."""
        return MODELS[self.model][1]

    @property
    def is_obstacle(self) -> bool:
        """Whether the object blocks walking (everything but the gate, a spawn area)."""
        return self.kind != "gate"

    @property
    def yaw(self) -> float:
        """Yaw in degrees."""
        return self.ypr[0]

    def corners(self) -> NDArray[np.float64]:
        """Footprint corners ``[4, 2]`` (counter-clockwise)."""
        return box_corners(self.pos[0], self.pos[1], self.scale[0], self.scale[1], self.yaw)


@dataclass(frozen=True)
class FactoryLayout:
    """A factory layout as Objects.xml describes it: its objects in file order and an id (the
    robot's rasterised view of it: :class:`heatfleet.rl.scenario.PlanningLayout`)."""

    objects: tuple[SceneObject, ...]
    layout_id: str = "layout"

    def by_kind(self, kind: str) -> list[SceneObject]:
        """Objects of one kind, in file order."""
        return [o for o in self.objects if o.kind == kind]

    def stations(self, station_type: int | None = None) -> list[SceneObject]:
        """Working stations, optionally of one type."""
        return [
            o
            for o in self.by_kind("station")
            if station_type is None or o.station_type == station_type
        ]

    def heatmap_grid(
        self, cell: float = 1.0, bounds: tuple[float, float, float, float] | None = None
    ) -> GridSpec:
        """The grid a layout's heatmaps cover.

        Args:
            cell: cell size (m).
            bounds: ``(xmin, ymin, xmax, ymax)`` of the area; by default the bounding box of
                the walls' centre lines (of all footprints when there are no walls).

        The STAR factory's heatmaps cover its 100 m square (100×100 cells at 1 m, STAR's
        10 000 graph nodes); its config passes those bounds because one inner wall of the STAR
        file (at (11.31, 43.20)) pokes 0.34 m through the top wall.
        """
        if bounds is None:
            walls = self.by_kind("wall")
            if walls:
                pts: list[NDArray[np.float64]] = []
                for w in walls:
                    c = w.corners()
                    if w.scale[0] >= w.scale[1]:  # centre line: midpoints of the short sides
                        pts.extend(((c[0] + c[3]) / 2, (c[1] + c[2]) / 2))
                    else:
                        pts.extend(((c[0] + c[1]) / 2, (c[2] + c[3]) / 2))
                arr = np.round(np.array(pts), 9)
            elif self.objects:
                arr = np.concatenate([o.corners() for o in self.objects])
            else:
                raise LayoutFormatError(self.layout_id, "layout has no objects to fit a grid to")
            lo, hi = arr.min(axis=0), arr.max(axis=0)
            bounds = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
        return GridSpec.covering(*bounds, cell=cell)


def _parse_tuple(source: str, line: int, attr: str, text: str) -> tuple[float, float, float]:
    m = _TUPLE.match(text)
    if not m:
        raise LayoutFormatError(
            source,
            f"{attr} must be '(a,b,c)' with three numbers (optionally 'meters'), got {text!r}",
            line,
        )
    a, b, c = (float(v) + 0.0 for v in m.groups())  # + 0.0 turns -0.0 into 0.0
    return (a, b, c)


class _Handler(xml.sax.ContentHandler):
    def __init__(self, source: str) -> None:
        super().__init__()
        self.source = source
        self.locator: xml.sax.xmlreader.Locator | None = None
        self.depth = 0
        self.raw: list[tuple[int, dict[str, str]]] = []
        self.saw_root = False

    def setDocumentLocator(self, locator: xml.sax.xmlreader.Locator) -> None:
        self.locator = locator

    def _line(self) -> int:
        line = self.locator.getLineNumber() if self.locator else None
        return line or 0  # 0: unknown, as on a field without a line

    def startElement(self, name: str, attrs: xml.sax.xmlreader.AttributesImpl) -> None:
        self.depth += 1
        if self.depth == 1:
            if name != "SmartObjects":
                raise LayoutFormatError(
                    self.source, f"root element must be <SmartObjects>, got <{name}>", self._line()
                )
            self.saw_root = True
        elif self.depth == 2 and name == "Object":
            self.raw.append((self._line(), {k: attrs[k] for k in attrs.getNames()}))
        else:
            raise LayoutFormatError(
                self.source,
                f"unexpected element <{name}>; <SmartObjects> holds <Object/> only",
                self._line(),
            )

    def endElement(self, name: str) -> None:
        self.depth -= 1


def _build_objects(source: str, raw: list[tuple[int, dict[str, str]]]) -> tuple[SceneObject, ...]:
    parsed = []
    for line, attrs in raw:
        for key in ("model", "pos", "scale"):
            if key not in attrs:
                raise LayoutFormatError(source, f"<Object> lacks the {key!r} attribute", line)
        model = attrs["model"]
        if model not in MODELS:
            raise LayoutFormatError(
                source, f"unknown model {model!r}; expected one of {', '.join(MODELS)}", line
            )
        pos = _parse_tuple(source, line, "pos", attrs["pos"])
        scale = _parse_tuple(source, line, "scale", attrs["scale"])
        if scale[0] <= 0 or scale[1] <= 0:
            raise LayoutFormatError(
                source, f"scale x and y must be > 0, got {attrs['scale']!r}", line
            )
        ypr = _parse_tuple(source, line, "yprDegree", attrs.get("yprDegree", "(0,0,0)"))
        name = attrs.get("name")
        if name is not None and (not name.strip() or any(ch.isspace() for ch in name)):
            raise LayoutFormatError(
                source,
                f"name {name!r} must be non-empty and hold no spaces (heatmap logs list names)",
                line,
            )
        parsed.append((line, model, name, pos, scale, ypr))
    given: dict[str, int] = {}
    for line, _, name, *_ in parsed:
        if name is not None:
            if name in given:
                raise LayoutFormatError(
                    source, f"name {name!r} is used twice (first on line {given[name]})", line
                )
            given[name] = line
    return with_labels(
        [
            SceneObject(model, name, pos, scale, ypr, "", line)
            for line, model, name, pos, scale, ypr in parsed
        ]
    )


def with_labels(objects: list[SceneObject]) -> tuple[SceneObject, ...]:
    """The objects with their labels: the name, or ``<model><k>`` numbered in order for unnamed
    ones, skipping numbers that a given name already uses."""
    given = {o.name for o in objects if o.name is not None}
    counters: dict[str, int] = {}
    out = []
    for o in objects:
        label = o.name
        if label is None:
            stem = o.model.lower().replace(" ", "")
            while True:
                counters[stem] = counters.get(stem, 0) + 1
                label = f"{stem}{counters[stem]}"
                if label not in given:
                    break
        out.append(replace(o, label=label))
    return tuple(out)


def parse_objects_xml(
    text: str | bytes, source: str = "<string>", layout_id: str = "layout"
) -> FactoryLayout:
    """Parse Objects.xml content; see :func:`read_objects_xml`."""
    handler = _Handler(source)
    data = text.encode("utf-8") if isinstance(text, str) else text
    try:
        defusedxml.sax.parseString(data, handler, forbid_dtd=False, forbid_entities=True)
    except defusedxml.DefusedXmlException as exc:
        raise LayoutFormatError(
            source,
            f"forbidden XML construct (entity declarations and external references are "
            f"refused): {exc}",
        ) from exc
    except xml.sax.SAXParseException as exc:
        raise LayoutFormatError(
            source, f"malformed XML: {exc.getMessage()}", exc.getLineNumber()
        ) from exc
    if not handler.saw_root:
        raise LayoutFormatError(source, "empty document; expected <SmartObjects>")
    return FactoryLayout(_build_objects(source, handler.raw), layout_id)


def read_objects_xml(path: str | Path, layout_id: str | None = None) -> FactoryLayout:
    """Read an Objects.xml file.

    Args:
        path: the file.
        layout_id: id of the layout (default: the file's stem).

    Raises:
        LayoutFormatError: naming the file and line for malformed XML, entity declarations,
            a wrong root, unknown models, missing attributes, malformed tuples or duplicate names.
    """
    path = Path(path)
    if not path.is_file():
        raise LayoutFormatError(path, "no such Objects.xml file")
    return parse_objects_xml(path.read_bytes(), str(path), layout_id or path.stem)


def _fmt(v: float) -> str:
    s = f"{v:.2f}"
    return s if float(s) == v else repr(float(v))


def _tuple(values: tuple[float, float, float]) -> str:
    return "(" + ",".join(_fmt(v) for v in values) + ")"


def format_objects_xml(layout: FactoryLayout) -> str:
    """Objects.xml text of a layout in STAR's style (one ``<Object/>`` per line)."""
    lines = ["<SmartObjects>"]
    for o in layout.objects:
        attrs = [f"model={quoteattr(o.model)}"]
        if o.name is not None:
            attrs.append(f"name={quoteattr(o.name)}")
        attrs.append(f'pos="{_tuple(o.pos)}"')
        attrs.append(f'scale="{_tuple(o.scale)}"')
        attrs.append(f'yprDegree="{_tuple(o.ypr)}"')
        lines.append(f"<Object {' '.join(attrs)} />")
    lines.append("</SmartObjects>")
    return "\n".join(lines) + "\n"


def write_objects_xml(path: str | Path, layout: FactoryLayout) -> None:
    """Write a layout as Objects.xml, atomically."""
    write_text_atomic(path, format_objects_xml(layout))
