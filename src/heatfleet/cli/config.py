"""heatfleet config …: the composed Hydra configuration."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from heatfleet.cli._common import guard

app = typer.Typer(help="The composed Hydra configuration.", no_args_is_help=True)


@app.command("show")
@guard
def config_show(
    overrides: Annotated[
        list[str] | None, typer.Argument(help="Hydra overrides, e.g. profile=tiny.")
    ] = None,
) -> None:
    """Print the validated configuration composed from conf/ (what params.yaml holds)."""
    from heatfleet.config import compose, to_yaml

    typer.echo(to_yaml(compose(overrides or [])), nl=False)


@app.command("write-params")
@guard
def config_write_params(
    overrides: Annotated[list[str] | None, typer.Argument(help="Hydra overrides.")] = None,
    out: Annotated[Path, typer.Option(help="Destination.")] = Path("params.yaml"),
) -> None:
    """Compose conf/ (with overrides) into params.yaml, as DVC's Hydra composition does."""
    from heatfleet.config import compose, to_yaml
    from heatfleet.io import write_text_atomic

    write_text_atomic(out, to_yaml(compose(overrides or [])))
    typer.echo(f"wrote {out}")
