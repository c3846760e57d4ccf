"""``cosim list powertrains``: the registered power trains, what they are, and their ports."""

from __future__ import annotations

from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from . import console

_out = console.out


def _list_powertrains(
    ports: Annotated[bool, typer.Option("--ports/--no-ports",
                                        help="Show every input and output with its unit")] = True,
) -> None:
    """List the registered power trains (entry-point group ``cosim.powertrains``), each built
    for the built-in vehicle's sprocket."""
    from cosim.sprocket import vehicle_sprocket_radius
    from powertrain import registry
    from powertrain.contract import INPUT_NAMES, unit

    table = Table(title="Power trains (name it in a scenario, or use package.module:factory "
                  "or an .fmu file)")
    table.add_column("name", style="bold")
    table.add_column("description")
    if ports:
        table.add_column("inputs")
        table.add_column("outputs")
    for name in registry.known_names():
        sys = registry.load(name, sprocket_radius=vehicle_sprocket_radius(""))
        row = [name, str(getattr(sys, "description", ""))]
        if ports:
            row.append(escape("\n".join(f"{n} [{unit(n)}]" for n in INPUT_NAMES)))
            row.append(escape("\n".join(f"{n} [{unit(n) or '-'}]" for n in sys.output_labels)))
        table.add_row(*row)
    _out.print(table)


def register(app: typer.Typer, list_app: typer.Typer) -> None:
    """Add ``cosim list powertrains`` to the command line."""
    list_app.command("powertrains")(_list_powertrains)
