"""``cosim list soils`` and ``cosim soil fit`` (bevameter calibration)."""

from __future__ import annotations

import datetime as _dt
import math
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from . import console

_out = console.out
_err = console.err


def _list_soils() -> None:
    """List the soil library: Bekker/Janosi constants in published units, and the source."""
    from fmus.tracked_vehicle.soil import load_soil, soil_names

    rows = []
    for name in soil_names():
        soil = load_soil(name)
        if soil.law == "firm":
            rows.append((name, "firm", f"k={soil.firm_stiffness:.3g} Pa/m", "",
                         f"mu={soil.firm_mu:g}", "", "", soil.source))
            continue
        rows.append((name, f"{soil.n:g}", f"{soil.k_c / 1e3:g}", f"{soil.k_phi / 1e3:g}",
                     f"{soil.cohesion / 1e3:g}", f"{math.degrees(soil.phi):.4g}",
                     f"{soil.K:g}", soil.source))
    table = Table(title="Soil library (k_c kN/m^(n+1), k_phi kN/m^(n+2), c kPa, phi deg, K m)")
    # a name is what the user types next: never cut or folded
    table.add_column("name", justify="left", no_wrap=True,
                     min_width=max(len(row[0]) for row in rows))
    for i, column in enumerate(("n", "k_c", "k_phi", "c", "phi", "K"), start=1):
        # numbers are never cut: at least as wide as the widest, the text columns give way
        widest = max(len(column), *(len(row[i]) for row in rows))
        table.add_column(column, justify="right", no_wrap=True, min_width=widest)
    # a narrow terminal gets the sources below the table rather than a column too thin to read
    inline = _out.width >= 120
    if inline:
        table.add_column("source", justify="left", overflow="fold", ratio=1)
    for row in rows:
        table.add_row(*(row if inline else row[:-1]))
    _out.print(table)
    if not inline:
        for row in rows:
            _out.print(f"{row[0]}: {row[-1]}")
    _out.print("K, K_L and C are assumptions (see fmus/tracked_vehicle/data/soils.toml); "
               "b in k_c/b is the track width.")


def _fit(
    plate: Annotated[Path, typer.Argument(help="Plate-sinkage CSV: plate_width_m, sinkage_m, "
                                          "pressure_Pa (at least two plate widths)")],
    shear: Annotated[Path, typer.Argument(help="Shear CSV: normal_pressure_Pa, "
                                          "shear_displacement_m, shear_stress_Pa")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Soil TOML file to write")],
    name: Annotated[str | None, typer.Option("--name", help="Soil name (default: the output "
                                             "file's stem)")] = None,
) -> None:
    """Fit k_c, k_phi, n, c, phi, K to bevameter data and write a soil TOML file."""
    from fmus.tracked_vehicle.soil import load_soil_file
    from fmus.tracked_vehicle.soil.fit import fit_bevameter

    if out.is_dir() or str(out).strip() in ("", "."):
        raise typer.BadParameter(f"--out {out} is a folder: give the soil file to write "
                                 f"(e.g. --out {Path(out, 'fitted_soil.toml')})")
    fit = fit_bevameter(plate, shear)
    soil_name = name or out.stem
    table = Table(title=f"Bevameter fit: {plate.name}, {shear.name}")
    for column in ("parameter", "value", "1-sigma", "unit", "determined"):
        table.add_column(column, justify="left" if column in ("parameter", "unit") else "right")
    for label, value, sigma, unit, determined in fit.rows():
        table.add_row(label, f"{value:.5g}", f"{sigma:.3g}", unit,
                      "yes" if determined else "[bold red]NO[/]")
    _out.print(table)
    _out.print(f"plate fit: R² = {fit.plate.r2:.5f}, RMS = {fit.plate.rms:.4g} Pa "
               f"({fit.plate.points} points)")
    _out.print(f"shear fit: R² = {fit.shear.r2:.5f}, RMS = {fit.shear.rms:.4g} Pa "
               f"({fit.shear.points} points)")
    for warning in fit.warnings:
        _err.print(f"[bold yellow]warning:[/] {escape(warning)}")
    source = (f"bevameter fit of {plate.name} and {shear.name} (cosim soil fit, "
              f"{_dt.date.today().isoformat()})")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(fit.toml_text(soil_name, source), encoding="utf-8")
    except OSError as exc:
        raise typer.BadParameter(f"--out {out}: cannot write the soil file: {exc}") from None
    load_soil_file(out)  # the written file must read back as a valid soil
    _out.print(f"wrote {out}")


def register(app: typer.Typer, list_app: typer.Typer) -> None:
    """Add ``cosim list soils`` and ``cosim soil fit``."""
    list_app.command("soils")(_list_soils)
    soil_app = typer.Typer(help="Soil tools: calibration from bevameter data.",
                           no_args_is_help=True)
    soil_app.command("fit")(_fit)
    app.add_typer(soil_app, name="soil")
