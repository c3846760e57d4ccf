"""``cosim sweep`` (parameter sweeps on Dask) and ``cosim export-ssp`` (the system as SSP)."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from ..sweep.expand import DEFAULT_MAX_RUNS
from . import console
from .run import TrustOption

_out = console.out
_DRY_RUN_ROWS = 50


def _sweep(
    sweep_file: Annotated[Path, typer.Argument(help="Sweep file (TOML): base scenario + axes")],
    out: Annotated[
        str | None, typer.Option("--out", "-o", help="Sweep folder (default: results/<name>)")
    ] = None,
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Address of a running Dask scheduler")
    ] = None,
    workers: Annotated[
        int | None, typer.Option("--workers", "-w", min=1, help="Local workers (default: cores)")
    ] = None,
    retry_failed: Annotated[
        bool, typer.Option("--retry-failed", help="Run failed and crashed points again")
    ] = False,
    dry_run: Annotated[bool, typer.Option("--dry-run", help="List the runs, run nothing")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar")] = False,
    max_runs: Annotated[int, typer.Option(
        "--max-runs", min=1, help="Allow a sweep of up to this many runs")] = DEFAULT_MAX_RUNS,
    trust_code: TrustOption = False,
) -> None:
    """Run a parameter sweep: one folder per run, summary.csv (+ .parquet) of the metrics.

    Resumable: run it again with the same --out and only runs that are new or changed (a
    changed set, base scenario or file it reads) are run.
    """
    from .. import trust
    from ..sweep import load_sweep, run_sweep
    from ..sweep.expand import check_count, check_sample, iter_runs

    trust.grant(trust_code)
    spec = load_sweep(sweep_file)
    count = check_count(spec, max_runs)  # before any run is made
    if dry_run:
        shown = list(itertools.islice(iter_runs(spec), _DRY_RUN_ROWS))
        check_sample(spec, shown)
        table = Table(title=f"{count} runs of {sweep_file}"
                      + (f" (the first {len(shown)})" if len(shown) < count else ""))
        table.add_column("run id", style="bold")
        for axis in spec.axes:
            table.add_column(axis.name)
        for run in shown:
            table.add_row(run.run_id, *(f"{run.parameters[a.name]!r}" for a in spec.axes))
        _out.print(table)
        return
    if out is not None and str(out).strip() in ("", "."):
        raise typer.BadParameter("--out is empty: give the sweep's folder")
    out_dir = Path(out) if out is not None else Path("results") / sweep_file.stem
    if out_dir.exists() and not out_dir.is_dir():
        raise typer.BadParameter(f"--out {out_dir}: a file of that name exists")
    result = run_sweep(spec, out_dir, scheduler=scheduler, workers=workers,
                       retry_failed=retry_failed, progress=not quiet, max_runs=max_runs)
    _out.print(
        f"Sweep: {len(result.records)} runs ({result.skipped} finished before, "
        f"{result.executed} run now) in {result.wall_time:.3g} s: "
        f"[green]{result.count('ok')} ok[/], [red]{result.count('failed')} failed[/], "
        f"[red]{result.count('crashed')} crashed[/]"
    )
    for record in result.records:
        if record.status != "ok":
            _out.print(f"  {record.run_id} {record.status}: {record.error[:300]}", markup=False)
    for line in result.limit_lines():
        _out.print(line)
    for name, path in result.files.items():
        _out.print(f"  {name:<16} {path}")
    if result.count("ok") < len(result.records):
        raise typer.Exit(1)


def _export_ssp(
    scenario: Annotated[str, typer.Argument(help="Scenario file or shipped scenario name")],
    out: Annotated[Path | None, typer.Option("--out", "-o", help="The .ssp file")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="Override a value")] = None,
    fmi: Annotated[int, typer.Option("--fmi", min=2, max=3,
                                     help="FMI version of the FMUs it builds (2 or 3)")] = 2,
) -> None:
    """Write the scenario's system as an SSP 1.0 archive (vehicle, power train, driver FMUs)."""
    from ..scenario import load_scenario
    from ..ssp import export_ssp
    from .run import resolve_scenario_path

    path = resolve_scenario_path(scenario)
    loaded = load_scenario(path, set_ or ())
    target = out if out is not None else Path("results") / f"{path.stem}.ssp"
    written = export_ssp(loaded, target, fmi_version=fmi)
    _out.print(f"SSP written: {written}")


def register(app: typer.Typer, list_app: typer.Typer) -> None:
    """Add ``sweep`` and ``export-ssp`` to the command line."""
    app.command("sweep")(_sweep)
    app.command("export-ssp")(_export_ssp)
