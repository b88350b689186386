"""The ``heatfleet`` command line: thin wrappers that parse, call the library and write; one
module per command group."""

from __future__ import annotations

from typing import Annotated

import typer

from heatfleet.cli import config, costmap, fleet, forecast, heatmap, layout, plan, rl, serve, sim

app = typer.Typer(
    help="heatfleet: human-aware fleet management of factory AMRs.",
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,  # a traceback must not print a run's arrays
)
app.add_typer(heatmap.app, name="heatmap")
app.add_typer(layout.app, name="layout")
app.add_typer(config.app, name="config")
app.add_typer(plan.app, name="plan")
app.add_typer(costmap.app, name="costmap")
app.add_typer(sim.app, name="sim")
app.add_typer(forecast.app, name="forecast")
app.add_typer(rl.app, name="rl")
app.add_typer(fleet.app, name="fleet")
app.command("wfc")(layout.wfc)
app.command("wfc-tiled")(layout.wfc_tiled)
app.command("simulate")(sim.simulate)
app.command("serve")(serve.serve)
app.command("replay")(serve.replay)


def _print_version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        typer.echo(f"heatfleet {version('heatfleet')}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_print_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """heatfleet: human-aware fleet management of factory AMRs."""


def main() -> None:
    """Entry point of the ``heatfleet`` console script."""
    app()
