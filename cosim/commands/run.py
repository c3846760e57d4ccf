"""``cosim run``, ``cosim validate`` and ``cosim list scenarios``."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from . import console

SCENARIOS_DIR = Path(__file__).resolve().parents[2] / "scenarios"
"""The shipped scenario files (``scenarios/`` at the top of the repository)."""

_out = console.out

_SET_HELP = "Override a scenario value, typed by the schema: --set master.stop_time=0.5"
ScenarioArg = Annotated[
    str, typer.Argument(help="Scenario file, or the name of a shipped one (cosim list scenarios)")
]
SetOption = Annotated[list[str] | None, typer.Option("--set", help=_SET_HELP)]
TrustOption = Annotated[bool, typer.Option(
    "--trust-code", help="Let the scenario's files import and run the code they name "
    "(power-train factories, force elements). Only for files you trust.")]
OverwriteOption = Annotated[bool, typer.Option(
    "--overwrite", help="Replace an earlier run in --out (its files are removed first)")]
_err = console.err


def print_warnings(warnings: list[str]) -> None:
    """Each warning as one line on stderr."""
    for warning in warnings:
        _err.print(f"[bold yellow]warning:[/] {escape(warning)}", highlight=False)


def shipped_scenarios() -> list[tuple[str, Path, str]]:
    """(name, path, description) of every shipped scenario file, sorted by name."""
    found = []
    for path in sorted(SCENARIOS_DIR.glob("*.toml")):
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
            description = str(data.get("description", ""))
        except (OSError, tomllib.TOMLDecodeError) as exc:
            description = f"(unreadable: {exc})"
        found.append((path.stem, path, description))
    return found


def resolve_scenario_path(scenario: str) -> Path:
    """A path as given, or the name of a shipped scenario (``ditch_detailed``)."""
    path = Path(scenario)
    if path.exists() or path.suffix == ".toml" or "/" in scenario:
        return path
    shipped = SCENARIOS_DIR / f"{scenario}.toml"
    return shipped if shipped.exists() else path


def _run(
    scenario: ScenarioArg,
    out: Annotated[
        str | None,
        typer.Option("--out", "-o", help="Results folder (default: results/<scenario name>); "
                     "a folder holding an earlier run is refused unless --overwrite"),
    ] = None,
    set_: SetOption = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar")] = False,
    overwrite: OverwriteOption = False,
    trust_code: TrustOption = False,
) -> None:
    """Run a scenario (or an SSP archive, with --set as for a scenario): results.csv, the
    resolved scenario, summary.json."""
    from .. import trust
    from ..results_folder import prepare_results_folder
    from ..scenario import load_scenario

    trust.grant(trust_code)
    path = resolve_scenario_path(scenario)
    out_given = out if out is not None else Path("results") / path.stem
    if path.suffix == ".ssp":  # a system structure (cosim export-ssp or another tool)
        from ..ssp import run_ssp

        summary = run_ssp(path, prepare_results_folder(out_given, overwrite),
                          progress=not quiet, overrides=set_ or ())
        for line in summary.report_lines():
            _out.print(line)
        if not summary.completed:
            raise typer.Exit(130 if summary.interrupted else 1)
        return
    loaded = load_scenario(path, set_ or ())
    print_warnings(loaded.warnings)
    for key, code, file, line in loaded.code_references:  # before the heavy imports
        trust.require_trust(file, key, code, line)
    out_dir = prepare_results_folder(out_given, overwrite)  # a bad file clears nothing
    from ..run import run  # after validation: a bad file fails before the heavy imports

    summary = run(loaded, out_dir, progress=not quiet)
    for line in summary.report_lines():
        _out.print(line)
    if not summary.completed:
        raise typer.Exit(130 if summary.interrupted else 1)


def _validate(
    scenario: ScenarioArg,
    set_: SetOption = None,
    show: Annotated[bool, typer.Option("--show", help="Print the resolved scenario")] = False,
) -> None:
    """Check a scenario file without running it; never imports code the files name."""
    from ..scenario import load_scenario

    path = resolve_scenario_path(scenario)
    loaded = load_scenario(path, set_ or ())
    from ..run import check_system  # every FMU's model description, every connection

    system = check_system(loaded)
    if show:
        _out.print(loaded.resolved_toml(), markup=False)
    print_warnings(loaded.warnings)
    for key, code, file, line in loaded.code_references:
        where = f"{file}" + (f", line {line}" if line else "")
        _out.print(f"[bold yellow]needs --trust-code:[/] {escape(key)} = '{code}' ({where}): "
                   "code named in a data file; validate imported nothing", highlight=False)
    master = loaded.master
    parts = []
    if loaded.has_vehicle:
        parts.append(f"{loaded.vehicle.fidelity} vehicle, soil "
                     f"'{loaded.soil.file or loaded.soil.name}', terrain "
                     f"'{loaded.terrain.label}'")
    if "powertrain" in loaded.builtin:
        parts.append(f"power train '{loaded.powertrain.model}'")
    if loaded.components:
        parts.append("components " + ", ".join(c.name for c in loaded.components))
    _out.print(
        f"[green]OK[/] {path}: {'; '.join(parts)}; {master.algorithm} at "
        f"{master.macro_step:g} s to {master.stop_time:g} s"
    )
    _out.print(system.wiring.describe(), markup=False)


def _list_scenarios() -> None:
    """The shipped scenario files with their descriptions."""
    table = Table(title=f"Shipped scenarios ({SCENARIOS_DIR})")
    table.add_column("name", style="bold")
    table.add_column("description")
    for name, _, description in shipped_scenarios():
        table.add_row(name, description)
    _out.print(table)
    _out.print("Run one with: cosim run <name> [--out DIR] [--set master.stop_time=2]")


def register(app: typer.Typer, list_app: typer.Typer) -> None:
    """Add ``run``, ``validate`` and ``list scenarios`` to the command line."""
    app.command("run")(_run)
    app.command("validate")(_validate)
    list_app.command("scenarios")(_list_scenarios)
