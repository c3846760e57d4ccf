"""``cosim replay RUN_DIR``: the 3-D replay and the side-view animation of a finished run,
rebuilt from its pose file without running it again (and a VTK time series on request)."""

from __future__ import annotations

from typing import Annotated

import typer

from . import console

_out = console.out


def _replay(
    run_dir: Annotated[str, typer.Argument(help="A run folder holding poses.npz")],
    replay: Annotated[bool, typer.Option(help="Write replay.html")] = True,
    animation: Annotated[bool, typer.Option(help="Write side_view.gif")] = True,
    vtk: Annotated[bool, typer.Option(help="Write poses_vtk/poses.pvd (ParaView)")] = False,
) -> None:
    """Rebuild replay.html and side_view.gif (and a VTK series) from RUN_DIR/poses.npz."""
    from cosim.replay import rebuild

    for name, written in rebuild(run_dir, replay=replay, animation=animation, vtk=vtk).items():
        _out.print(f"  {name:<10} {written.path} ({written.note})")


def register(app: typer.Typer, list_app: typer.Typer) -> None:
    """Add ``cosim replay``."""
    app.command("replay")(_replay)
