"""What the command groups share: the bad-input guard, option parsers and the options that more
than one command takes (their help and types in one place).

A typer command takes one parameter per option, so a command may take more than eight.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, ParamSpec, TypeVar, cast

import typer

from heatfleet.errors import ConfigError, InputError
from heatfleet.followers import Follower
from heatfleet.grid import GridError, GridSpec

if TYPE_CHECKING:
    from heatfleet.config import HeatfleetConfig
    from heatfleet.layout.objects_xml import FactoryLayout

P = ParamSpec("P")
R = TypeVar("R")


def guard(fn: Callable[P, R]) -> Callable[P, R]:
    """Turn bad-input errors into one line on stderr and exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        try:
            return fn(*args, **kwargs)
        except (InputError, ConfigError, GridError) as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from None

    return wrapper


def floats(text: str, n: int, what: str) -> list[float]:
    """``n`` comma-separated numbers from an option ``what``."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != n:
        raise InputError(what, f"expected {n} comma-separated numbers, got {text!r}")
    return values


def grid_option(text: str | None) -> GridSpec | None:
    """A ``--grid x0,y0,cell,nx,ny`` option (None when not given)."""
    if text is None:
        return None
    x0, y0, cell, nx, ny = floats(text, 5, "--grid")
    if nx != int(nx) or ny != int(ny):
        raise InputError("--grid", f"nx and ny must be whole numbers, got {text!r}")
    return GridSpec(x0, y0, cell, int(nx), int(ny))


def layout_on_grid(
    objects_xml: Path, cell: float, bounds: str | None
) -> tuple[FactoryLayout, GridSpec]:
    """An Objects.xml layout and its grid of ``--cell`` cells over ``--bounds`` (fitted to
    the layout when not given)."""
    from heatfleet.layout.objects_xml import read_objects_xml

    layout = read_objects_xml(objects_xml)
    return layout, layout.heatmap_grid(cell, bounds_option(bounds))


def bounds_option(text: str | None) -> tuple[float, float, float, float] | None:
    """A ``--bounds xmin,ymin,xmax,ymax`` option (None when not given)."""
    if not text:
        return None
    b = floats(text, 4, "--bounds")
    return (b[0], b[1], b[2], b[3])


def configured(overrides: list[str] | None) -> HeatfleetConfig:
    """The validated configuration composed from ``conf/`` with Hydra ``overrides`` (from the
    user's cache when the same composition was made before)."""
    from heatfleet.config import validate

    return validate(compose_cached(overrides or []))


def compose_cached(overrides: list[str] | None = None) -> dict[str, Any]:
    """:func:`heatfleet.config.compose` of the project's ``conf/``, kept in the user's cache
    (``config/``) by the conf files' contents, the overrides and the code, so that a command
    starts without Hydra when nothing changed (Hydra's composition is most of a config's
    start-up)."""
    import contextlib
    import hashlib
    import json

    from heatfleet import config
    from heatfleet.cache import cache_root, code_fingerprint
    from heatfleet.io import write_text_atomic

    conf = config.conf_dir()
    h = hashlib.sha256(code_fingerprint().encode())
    h.update(json.dumps(list(overrides or [])).encode())
    for path in sorted(conf.rglob("*.yaml")):
        h.update(path.relative_to(conf).as_posix().encode())
        h.update(path.read_bytes())
    key = h.hexdigest()
    entry = cache_root() / "config" / f"{key}.json"
    try:
        stored = json.loads(entry.read_text())
        if stored.get("key") == key:
            return cast(dict[str, Any], stored["params"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        pass
    params = config.compose(overrides)
    with contextlib.suppress(OSError):
        write_text_atomic(entry, json.dumps({"key": key, "params": params}))
    return params


GridOpt = Annotated[
    str | None, typer.Option(help="Grid as x0,y0,cell,nx,ny (metres; cells in STAR's order).")
]
ObjectsXmlArg = Annotated[Path, typer.Argument(help="Objects.xml layout.")]
CellOpt = Annotated[float, typer.Option(help="Cell size (m) of the layout's grid.")]
BoundsOpt = Annotated[
    str | None, typer.Option(help="Grid area xmin,ymin,xmax,ymax (default: fitted to the layout).")
]
OverridesArg = Annotated[
    list[str] | None, typer.Argument(help="Hydra overrides of conf/, e.g. sim.dt=0.1.")
]
SeedOpt = Annotated[int, typer.Option(help="Seed of what is drawn at random.")]
FollowerOpt = Annotated[
    Follower | None, typer.Option(help="What moves the robot: the RL agent or a baseline (a)-(d).")
]

PolicyOpt = Annotated[
    Path | None,
    typer.Option(help="A trained policy, spec.json beside it (default: --models's rl/policy.pt)."),
]
DataOpt = Annotated[Path, typer.Option(help="The pipeline's data folder (layouts, costmaps).")]
ModelsOpt = Annotated[Path, typer.Option(help="The models folder (a learned forecaster).")]
