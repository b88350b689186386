"""What the command groups share: the bad-input guard and option parsers."""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer

from heatfleet.errors import ConfigError, InputError
from heatfleet.grid import GridError, GridSpec

F = TypeVar("F", bound=Callable[..., Any])


def guard(fn: F) -> F:
    """Turn bad-input errors into one line on stderr and exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except (InputError, ConfigError, GridError) as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from None

    return wrapper  # type: ignore[return-value]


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


GridOpt = Annotated[
    str | None, typer.Option(help="Grid as x0,y0,cell,nx,ny (metres; cells of the seed order).")
]

PolicyOpt = Annotated[Path, typer.Option(help="A trained policy (its spec.json beside it).")]
DataOpt = Annotated[Path, typer.Option(help="The pipeline's data folder (layouts, costmaps).")]
ModelsOpt = Annotated[Path, typer.Option(help="The models folder (a learned forecaster).")]
