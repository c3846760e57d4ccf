"""``cosim list terrains`` (kinds, parameters, shipped files) and ``cosim terrain profile``."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from . import console

_out = console.out


def _default_text(default: object) -> str:
    from fmus.tracked_vehicle.terrain.spec import REQUIRED

    if default is REQUIRED:
        return "required"
    if default is None:
        return "-"
    return f"{default:g}" if isinstance(default, float) else str(default)


def _list_terrains() -> None:
    """List the terrain kinds (parameters, units, defaults) and the shipped terrain files."""
    from fmus.tracked_vehicle.terrain import TERRAIN_DIR, TERRAIN_KINDS, shipped_terrains

    table = Table(title="Terrain kinds (X forward, Y left, Z up; SI units)")
    for column in ("kind", "parameter", "unit", "default", "meaning"):
        table.add_column(column)
    for kind in TERRAIN_KINDS.values():
        table.add_row(f"[bold]{kind.name}[/]", "", "", "", kind.summary)
        for p in kind.parameters:
            table.add_row("", p.name, p.unit, _default_text(p.default), p.doc)
    _out.print(table)
    _out.print("Every kind but 'slope' also takes grade_percent and lateral_grade_percent "
               "(a base tilt, %), and [[soil_patch]] tables: soil, x_min, x_max, y_min, y_max "
               "[m] (the last matching patch wins).")
    files = Table(title=f"Shipped terrain files ({TERRAIN_DIR})")
    files.add_column("name")
    files.add_column("description")
    for name, _, description in shipped_terrains():
        files.add_row(name, description)
    _out.print(files)
    _out.print("Use a shipped terrain by name or any description file as the scenario's "
               "terrain.file (or the FMU parameter terrain_file).")


def _profile(
    terrain_file: Annotated[str, typer.Argument(help="Terrain description file or shipped "
                                                "terrain name (see `cosim list terrains`)")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for terrain_profile.csv "
                                      "and terrain_profile.png")],
    x_start: Annotated[float, typer.Option("--x-start", help="First X [m]")] = -5.0,
    x_end: Annotated[float, typer.Option("--x-end", help="Last X [m]")] = 50.0,
    step: Annotated[float, typer.Option("--step", help="X spacing [m]")] = 0.01,
    track_y: Annotated[float, typer.Option("--track-y", help="|Y| of the track centre lines "
                                           "[m] (M113: 1.08)")] = 1.08,
) -> None:
    """Sample a terrain along both track centre lines: height, slope angle and soil."""
    import numpy as np

    from fmus.tracked_vehicle.terrain import load_terrain

    if not (x_end > x_start and step > 0 and (x_end - x_start) / step <= 1e7):
        raise typer.BadParameter("need --x-end > --x-start and 0 < --step (at most 1e7 points)")
    terrain = load_terrain(terrain_file)
    x = np.arange(x_start, x_end + 0.5 * step, step)
    columns = {"x_m": x}
    for side, y in (("left", track_y), ("right", -track_y)):
        normal = terrain.normal(x, y)
        columns[f"z_{side}_m"] = terrain.height(x, y)
        columns[f"slope_{side}_deg"] = np.degrees(np.arctan2(-normal[:, 0], normal[:, 2]))
        columns[f"soil_{side}"] = terrain.soil_index(x, y)
    out.mkdir(parents=True, exist_ok=True)
    csv = out / "terrain_profile.csv"
    data = np.column_stack(list(columns.values()))
    np.savetxt(csv, data, delimiter=",", header=",".join(columns), comments="",
               fmt=["%.6f"] + ["%.6f", "%.3f", "%d"] * 2)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 3.5))
    ax.plot(x, columns["z_left_m"], label=f"left track (y = {track_y:g} m)")
    ax.plot(x, columns["z_right_m"], label=f"right track (y = {-track_y:g} m)", alpha=0.8)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(textwrap.fill(terrain.description, 150), fontsize=8)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    png = out / "terrain_profile.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    _out.print(terrain.description, markup=False)
    _out.print(f"wrote {csv} and {png}")


def register(app: typer.Typer, list_app: typer.Typer) -> None:
    """Add ``cosim list terrains`` and ``cosim terrain profile``."""
    list_app.command("terrains")(_list_terrains)
    terrain_app = typer.Typer(help="Terrain tools: inspect a terrain along the tracks.",
                              no_args_is_help=True)
    terrain_app.command("profile")(_profile)
    app.add_typer(terrain_app, name="terrain")
