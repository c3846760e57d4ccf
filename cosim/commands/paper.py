"""``cosim paper CASE --out DIR``: the reference paper's checks as runnable cases."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from . import console

_out = console.out


def _paper(
    case: Annotated[str, typer.Argument(
        help="fig7 | fig8 | terramechanics | ride-modes | ride-limit | firm-ground | "
             "ditch-bands | all")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the CSV and PNG files")]
    = Path("results/paper"),
) -> None:
    """Run a check of the reference paper (or a classical comparison); write CSV and PNG."""
    from ..errors import CosimError
    from ..paper import CASES

    names = list(CASES) if case == "all" else [case]
    for name in names:
        if name not in CASES:
            raise CosimError(f"unknown case '{name}'; known: {', '.join(CASES)}, all")
    for name in names:
        _out.print(f"[bold]{name}[/]: running ...")
        result = CASES[name](out)
        _out.print(json.dumps(result.summary, indent=2))
        for f in result.files:
            _out.print(f"  wrote {f}")
        _out.print(f"  ({result.wall_time:.1f} s)")


def register(app: typer.Typer, list_app: typer.Typer) -> None:
    """Add ``cosim paper``."""
    app.command("paper")(_paper)
