"""``cosim rig shear`` and ``cosim rig sinkage``: the single-link soil rigs (paper §3.1)."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from . import console

_out = console.out


def _parse_loads(text: str) -> list[float]:
    try:
        loads = [float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise typer.BadParameter(f"comma-separated loads in N, got {text!r}") from None
    if not loads or not all(np.isfinite(w) and w > 0 for w in loads):
        raise typer.BadParameter(f"loads must be positive numbers in N, got {text!r}")
    return loads


def _write_csv(path: Path, columns: tuple[str, ...], data: list[np.ndarray]) -> None:
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        for row in zip(*data, strict=True):
            writer.writerow([f"{v:.10g}" for v in row])


def _soil(name: str | None, section: str, law: str | None = None):
    from fmus.tracked_vehicle.soil import load_soil
    from fmus.tracked_vehicle.soil.rigs import rig_defaults

    soil = load_soil(name or rig_defaults()[section]["soil"])
    if law is not None and law != soil.law:
        soil = dataclasses.replace(soil, law=law)
    return soil


def _shear(
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for shear_rig.csv/.png")],
    soil: Annotated[str | None, typer.Option("--soil", help="Library soil or soil TOML file "
                                             "(default: the rig data file's)")] = None,
    loads: Annotated[str | None, typer.Option("--loads", help="Vertical loads [N], "
                                              "comma-separated")] = None,
) -> None:
    """Drag one link under constant vertical loads: tau/p vs shear displacement (paper Fig. 5)."""
    from fmus.tracked_vehicle.soil.rigs import shear_rig

    result = shear_rig(_soil(soil, "shear"), loads=_parse_loads(loads) if loads else None)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "shear_rig.csv"
    _write_csv(csv_path, ("load_N", "shear_displacement_m", "normalized_shear_stress"),
               [result.load_N, result.shear_displacement_m, result.normalized_shear_stress])
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for load in dict.fromkeys(result.load_N.tolist()):
        j, ratio = result.curve(load)
        line, = ax.plot(j, ratio, label=f"vertical load {load / 1e3:g} kN")
        ax.axhline(result.asymptote(load), color=line.get_color(), ls=":", lw=0.8)
        _out.print(f"load {load:g} N: sinkage {result.sinkage_m[load] * 1e3:.3g} mm, tau/p at "
                   f"{j[-1]:.3g} m = {ratio[-1]:.4f} (closed-form level "
                   f"{result.asymptote(load):.4f})")
    ax.set_xlabel("shear displacement [m]")
    ax.set_ylabel("normalized shear stress τ/p [-]")
    ax.set_title(f"Single-link shear rig, soil '{result.soil.name}', link "
                 f"{result.link.length:g} m × {result.link.width:g} m\n"
                 "(dotted: closed-form level c/p + tan φ)", fontsize=10)
    ax.set_xlim(0.0, float(result.shear_displacement_m.max()))
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    png_path = out / "shear_rig.png"
    fig.savefig(png_path, dpi=120)
    plt.close(fig)
    _out.print(f"wrote {csv_path} and {png_path}")


def _sinkage(
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for sinkage_rig.csv/.png")],
    soil: Annotated[str | None, typer.Option("--soil", help="Library soil or soil TOML file "
                                             "(default: the rig data file's)")] = None,
    law: Annotated[str | None, typer.Option("--law", help="Override the soil's law: bekker or "
                                            "repetitive")] = None,
    loads: Annotated[str | None, typer.Option("--loads", help="Peak load of each cycle [N], "
                                              "comma-separated")] = None,
) -> None:
    """Load one link up and down: pressure vs sinkage with the rebound."""
    from fmus.tracked_vehicle.soil.rigs import sinkage_rig

    if law is not None and law not in ("bekker", "repetitive"):
        raise typer.BadParameter(f"--law must be bekker or repetitive, got {law!r}")
    result = sinkage_rig(_soil(soil, "sinkage", law),
                         peak_loads=_parse_loads(loads) if loads else None)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "sinkage_rig.csv"
    _write_csv(csv_path, ("time_s", "sinkage_m", "pressure_Pa"),
               [result.time_s, result.sinkage_m, result.pressure_Pa])
    s = result.soil
    fig, (ax, ax_t) = plt.subplots(1, 2, figsize=(11, 4.5))
    ax.plot(result.sinkage_m * 1e3, result.pressure_Pa / 1e3, label="rig (compiled link force)")
    z = np.linspace(0.0, float(result.sinkage_m.max()) * 1.05, 200)
    if s.law != "firm":
        ax.plot(z * 1e3, s.modulus(result.link.width) * z**s.n / 1e3, "k--", lw=0.8,
                label="virgin curve (k_c/b + k_φ) z^n")
    ax.set_xlabel("sinkage [mm]")
    ax.set_ylabel("pressure [kPa]")
    ax.set_title(f"Sinkage rig, soil '{s.name}', law '{s.law}'", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend()
    ax_t.plot(result.time_s, result.sinkage_m * 1e3, label="sinkage [mm]")
    ax_t2 = ax_t.twinx()
    ax_t2.plot(result.time_s, result.pressure_Pa / 1e3, color="C1", label="pressure [kPa]")
    ax_t.set_xlabel("time [s]")
    ax_t.set_ylabel("sinkage [mm]", color="C0")
    ax_t2.set_ylabel("pressure [kPa]", color="C1")
    ax_t.set_title("load cycle in time (pressure reaches 0 while still below ground)",
                   fontsize=10)
    ax_t.grid(alpha=0.3)
    fig.tight_layout()
    png_path = out / "sinkage_rig.png"
    fig.savefig(png_path, dpi=120)
    plt.close(fig)
    end = result.sinkage_m[-1]
    _out.print(f"peak sinkage {result.sinkage_m.max() * 1e3:.4g} mm at "
               f"{result.pressure_Pa.max() / 1e3:.4g} kPa; unloaded at {end * 1e3:.4g} mm "
               "below the surface")
    _out.print(f"wrote {csv_path} and {png_path}")


def register(app: typer.Typer, list_app: typer.Typer) -> None:
    """Add ``cosim rig shear`` and ``cosim rig sinkage``."""
    rig_app = typer.Typer(help="Single-link soil test rigs (paper section 3.1).",
                          no_args_is_help=True)
    rig_app.command("shear")(_shear)
    rig_app.command("sinkage")(_sinkage)
    app.add_typer(rig_app, name="rig")
