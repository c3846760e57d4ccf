"""Run a sweep on Dask distributed: one folder per run, one record per run, resumable.

Each run executes in a worker *process* (never a thread: the vehicle FMU and numba kernels
hold the GIL and keep process-wide state). A run that raises is recorded as ``failed`` with
its error by the worker itself; a worker that dies under a run (``os._exit``, a segfault in
native code, the memory limit) is recorded as ``crashed`` by the client. On a local cluster
the scheduler is told ``allowed-failures = 0``: the task whose worker died is not handed to
the next worker (a deterministic crash would otherwise kill workers one after the other), the
nanny restarts the worker, and the other runs go on. ``worker-saturation = 1`` keeps one
task per single-threaded worker, but the scheduler can still count a run that was being
handed to the dying worker (or whose result it held) as killed with it: so each run recorded
``crashed`` is run once more, alone on the cluster, and keeps that record only if its worker
dies again.

Every run folder holds ``sweep_run.json`` (id, parameters, status, error, metrics, wall
time), written last and atomically: a folder with that file is finished, and running the
same sweep again skips it (``retry_failed`` re-runs the failed and crashed ones).
"""

from __future__ import annotations

import functools
import json
import logging
import math
import os
import shutil
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from .expand import DEFAULT_MAX_RUNS, RunSpec, expand
from .spec import SweepSpec

RECORD_FILE = "sweep_run.json"
RUNS_DIR = "runs"
SUMMARY_CSV = "summary.csv"
SUMMARY_PARQUET = "summary.parquet"
STATUSES = ("ok", "failed", "crashed")

RunFunction = Callable[[RunSpec, Path], None]
"""Runs one sweep point into its folder; raises on failure (tests inject their own)."""


@dataclass
class RunRecord:
    """What became of one run (also ``<run folder>/sweep_run.json``).

    Parameters
    ----------
    run_id : str
        Stable id of the parameter set.
    parameters : dict
        Axis name -> value.
    status : str
        ``ok``, ``failed`` (the run raised or stopped early) or ``crashed`` (its worker died).
    error : str
        The error message; empty when ok.
    metrics : dict
        Metric name -> value (NaN where it could not be computed; all NaN unless ok: a
        failed run's trace is not a result).
    wall_time : float
        Wall-clock time of the run [s] (NaN for a crash).
    out_dir : str
        The run folder.
    """

    run_id: str
    parameters: dict[str, Any]
    status: str
    error: str = ""
    metrics: dict[str, Any] = field(default_factory=dict)
    wall_time: float = float("nan")
    out_dir: str = ""

    def write(self) -> None:
        """Write the record atomically into its run folder."""
        folder = Path(self.out_dir)
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / (RECORD_FILE + ".tmp")
        tmp.write_text(json.dumps(_json_clean(asdict(self)), indent=1) + "\n", encoding="utf-8")
        os.replace(tmp, folder / RECORD_FILE)

    @classmethod
    def read(cls, folder: Path) -> RunRecord | None:
        """The record in a run folder, None if there is none (or it is unreadable)."""
        try:
            data = json.loads((folder / RECORD_FILE).read_text(encoding="utf-8"))
            record = cls(**data)
        except (OSError, ValueError, TypeError):
            return None
        record.metrics = {k: (float("nan") if v is None else v) for k, v in record.metrics.items()}
        return record if record.status in STATUSES else None


def _json_clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_clean(v) for v in value]
    return value


def simulate(run: RunSpec, out_dir: Path, vehicle_fmu: str | None = None) -> None:
    """The default run function: load the scenario with the run's overrides and run it.

    Parameters
    ----------
    run : RunSpec
        The sweep point.
    out_dir : Path
        Its folder.
    vehicle_fmu : str, optional
        A built vehicle FMU to use (the sweep's own copy); None: build or fetch it from the
        content cache as ``cosim run`` does.

    Raises
    ------
    RuntimeError
        When the run stopped before its stop time (the summary's reason).
    """
    from ..run import run as run_scenario
    from ..run import vehicle_from_fmu, vehicle_parameters
    from ..scenario import load_scenario

    scenario = load_scenario(run.base, run.overrides)
    factory = vehicle_from_fmu
    if vehicle_fmu is not None:
        def factory(sc: Any, folder: Path) -> Any:
            from ..components.fmu3 import open_fmu
            from ..scenario.schema import VEHICLE

            return open_fmu(vehicle_fmu, name=VEHICLE,
                                parameters=vehicle_parameters(sc, folder))
    summary = run_scenario(scenario, out_dir, progress=False, vehicle_factory=factory)
    if not summary.completed:
        raise RuntimeError(f"stopped at t = {summary.stopped_at:.6g} s: {summary.reason}")


def execute_run(run: RunSpec, out_dir: str, metrics: Sequence[str],
                run_function: RunFunction | None = None) -> dict[str, Any]:
    """Worker side: run one point, collect its metrics, write and return its record.

    Never raises for a failing run: the error is the record's. Only the death of the
    process itself escapes (and is recorded by the client as a crash).
    """
    from ..results_folder import prepare_results_folder
    from .metrics import collect

    folder = Path(out_dir)
    (folder / RECORD_FILE).unlink(missing_ok=True)
    prepare_results_folder(folder, overwrite=True)  # an earlier attempt's files go first
    folder.mkdir(parents=True, exist_ok=True)
    record = RunRecord(run.run_id, dict(run.parameters), "ok", out_dir=str(folder))
    t0 = time.perf_counter()
    try:
        (run_function or simulate)(run, folder)
    except Exception as exc:  # the run's own failure: recorded, the sweep goes on
        record.status = "failed"
        record.error = f"{type(exc).__name__}: {exc}".strip()
        (folder / "error.txt").write_text(traceback.format_exc(), encoding="utf-8")
    record.wall_time = time.perf_counter() - t0
    if record.status == "ok" and (folder / "summary.json").exists():
        try:
            record.metrics = collect(folder, metrics)
        except Exception as exc:  # metrics are a by-product: never lose the run over them
            record.metrics = {name: float("nan") for name in metrics}
            record.metrics["_notes"] = {"all": f"metrics not collected: {exc}"}
    else:
        record.metrics = {name: float("nan") for name in metrics}
    record.write()
    return asdict(record)


@dataclass
class SweepResult:
    """The outcome of :func:`run_sweep`.

    Parameters
    ----------
    records : list of RunRecord
        Every run of the sweep, in expansion order (skipped ones from their folders).
    skipped : int
        Runs found finished and not run again.
    executed : int
        Runs executed now.
    wall_time : float
        Wall time of the whole call [s], cluster start included.
    files : dict
        ``summary_csv`` (and ``summary_parquet`` when pyarrow is installed) -> path.
    """

    records: list[RunRecord]
    skipped: int
    executed: int
    wall_time: float
    files: dict[str, str]
    limits: list[dict[str, Any]] = field(default_factory=list)

    def limit_lines(self) -> list[str]:
        """The ``[limit]`` results as text for the command line."""
        lines = []
        for row in self.limits:
            group = f"{row['by']} = {row['group']!r}: " if row["by"] else ""
            at = ("not reached in the swept range" if row["at"] is None
                  else f"{row['over']} = {row['at']:.4g}")
            lines.append(f"  {group}{row['metric']} reaches {row['value']:g} at {at}")
        return lines

    def count(self, status: str) -> int:
        """How many runs have this status."""
        return sum(r.status == status for r in self.records)


def _local_cluster(n_workers: int) -> Any:
    import dask
    from distributed import LocalCluster

    with dask.config.set({
        "distributed.scheduler.allowed-failures": 0,
        "distributed.scheduler.worker-saturation": 1.0,
        "distributed.worker.daemon": False,
        # a worker's bookkeeping threads took 3-4 % of its core from the run (statistical
        # profiler every 10 ms, monitors every 20-500 ms; measured 0.4 % without them)
        "distributed.worker.profile.enabled": False,
        "distributed.admin.tick.interval": "1s",
        "distributed.admin.system-monitor.interval": "2s",
        "distributed.worker.memory.monitor-interval": "1s",
    }):
        return LocalCluster(
            n_workers=n_workers, threads_per_worker=1, processes=True,
            dashboard_address=":0", silence_logs=logging.CRITICAL,
            # one core per worker: no hidden BLAS/numba thread pools fighting over it
            env={"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
                 "NUMBA_NUM_THREADS": "1"},
        )


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    run_function: RunFunction | None = None,
    retry_failed: bool = False,
    progress: bool = True,
    max_runs: int = DEFAULT_MAX_RUNS,
) -> SweepResult:
    """Run every point of a sweep that is not finished yet, then write the summary table.

    Parameters
    ----------
    spec : SweepSpec
        From :func:`cosim.sweep.load_sweep`.
    out_dir : str or Path
        Sweep folder: ``runs/<run id>/`` per run, ``summary.csv`` (+ ``summary.parquet``).
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``); its own
        ``allowed-failures`` setting then decides how often a crashing run is retried.
    workers : int, optional
        Workers of the local cluster (default: the sweep file's ``workers``, else one per
        core).
    run_function : callable, optional
        ``f(run, folder)`` instead of running the scenario (must be importable by the
        workers).
    retry_failed : bool
        Run failed and crashed points again (finished ok ones are always skipped).
    progress : bool
        Show a rich progress bar.
    max_runs : int
        Refuse a sweep with more runs than this (counted before any is made).

    Returns
    -------
    SweepResult
    """
    t_start = time.perf_counter()
    out = Path(out_dir)
    runs = expand(spec, max_runs=max_runs)
    (out / RUNS_DIR).mkdir(parents=True, exist_ok=True)
    (out / "sweep.toml").write_text(spec.path.read_text(encoding="utf-8"), encoding="utf-8")
    records: dict[str, RunRecord] = {}
    pending: list[RunSpec] = []
    for run in runs:
        found = RunRecord.read(out / RUNS_DIR / run.run_id)
        if found is not None and (found.status == "ok" or not retry_failed):
            records[run.run_id] = found
        else:
            pending.append(run)
    skipped = len(records)
    if pending:
        if run_function is None:
            run_function = functools.partial(simulate, vehicle_fmu=str(sweep_vehicle_fmu(out)))
        executed = _execute(pending, out, spec.metrics, run_function, scheduler,
                            workers or spec.workers or default_workers(), progress, skipped,
                            len(runs))
        # the records on disk are what a resume reads: the summary is made from them too
        for run_id, record in executed.items():
            records[run_id] = RunRecord.read(Path(record.out_dir)) or record
    ordered = [records[r.run_id] for r in runs]
    files = write_summary(ordered, out, [a.name for a in spec.axes], spec.metrics)
    limits = limit_table(ordered, spec)
    if limits:
        files["limits_csv"] = str(_write_limits(limits, out))
    return SweepResult(ordered, skipped, len(pending), time.perf_counter() - t_start, files,
                       limits)


def limit_table(records: Sequence[RunRecord], spec: SweepSpec) -> list[dict[str, Any]]:
    """Where ``spec.limit.metric`` first reaches its value along ``over``, per ``by`` group.

    Only ``ok`` runs count; the crossing is interpolated linearly
    (:func:`cosim.sweep.ride.limiting_value`).
    """
    from .ride import limiting_value

    lim = spec.limit
    if lim is None:
        return []
    groups: dict[Any, list[RunRecord]] = {}
    for r in records:
        if r.status == "ok":
            groups.setdefault(r.parameters.get(lim.by) if lim.by else None, []).append(r)
    rows = []
    for group, members in groups.items():
        x = [float(r.parameters[lim.over]) for r in members]
        y = [float(r.metrics.get(lim.metric, float("nan"))) for r in members]
        rows.append({"by": lim.by, "group": group, "metric": lim.metric, "over": lim.over,
                     "value": lim.value, "at": limiting_value(x, y, lim.value),  # type: ignore[arg-type]
                     "runs": len(members)})
    return rows


def _write_limits(rows: list[dict[str, Any]], out: Path) -> Path:
    import csv

    path = out / "limits.csv"
    with open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows({k: ("" if v is None else v) for k, v in row.items()} for row in rows)
    return path


def sweep_vehicle_fmu(out: Path) -> Path:
    """The vehicle FMU every run of this sweep uses: ``<out>/vehicle.fmu``.

    Built (or fetched from the content cache) once, here, and copied into the sweep folder:
    parallel workers never race to build it, and every run of the sweep steps the very same
    FMU even if the sources change while it runs.
    """
    from fmus.tracked_vehicle.fmu import build_fmu

    from ..run import fmu_cache_dir

    built = build_fmu(fmu_cache_dir())
    target = out / "vehicle.fmu"
    tmp = out / "vehicle.fmu.tmp"
    shutil.copyfile(built, tmp)
    os.replace(tmp, target)
    return target


def _execute(pending: list[RunSpec], out: Path, metrics: Sequence[str],
             run_function: RunFunction | None, scheduler: str | None, n_workers: int,
             progress: bool, done_before: int, total: int) -> dict[str, RunRecord]:
    from distributed import Client, as_completed

    saved_path = sys.path[:]
    sys.path[:] = [p for p in sys.path if not _holds_fmu_packages(p)]
    cluster = client = None
    records: dict[str, RunRecord] = {}
    bar = _Progress(total, done_before, progress)
    try:
        cluster = None if scheduler else _local_cluster(min(n_workers, len(pending)))
        client = Client(scheduler if scheduler else cluster)
        futures = {}
        for run in pending:
            folder = str(out / RUNS_DIR / run.run_id)
            future = client.submit(execute_run, run, folder, tuple(metrics), run_function,
                                   key=f"sweep-run-{run.run_id}", pure=False, retries=0)
            futures[future.key] = (future, run, folder)
        for future in as_completed([f for f, _, _ in futures.values()]):
            _, run, folder = futures.pop(future.key)
            try:
                record = RunRecord(**future.result())
            except Exception as exc:  # the worker died (KilledWorker) or lost the task
                record = _crashed(run, folder, metrics, _crash_message(exc))
            # let the result go: a finished result held only by a worker that dies later
            # would otherwise be computed again (and its record rewritten)
            future.release()
            records[run.run_id] = record
            bar.advance(record.status)
        # tell a crash from a bystander: each crashed run once more, nothing else running
        for run in pending:
            if records[run.run_id].status != "crashed":
                continue
            folder = str(out / RUNS_DIR / run.run_id)
            future = client.submit(execute_run, run, folder, tuple(metrics), run_function,
                                   key=f"sweep-run-{run.run_id}-alone", pure=False, retries=0)
            try:
                records[run.run_id] = RunRecord(**future.result())
            except Exception as exc:
                records[run.run_id] = _crashed(
                    run, folder, metrics, _crash_message(exc) + " (died again when run alone)")
            future.release()
    finally:
        bar.close()
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
        sys.path[:] = saved_path
    return records


def _holds_fmu_packages(entry: str) -> bool:
    """Whether a ``sys.path`` entry holds FMU root packages (``<model>_<hash>_pkg``).

    Worker processes are spawned with this process's ``sys.path``. After an FMU was loaded
    here (``build_fmu`` checks a new build by loading it) the list holds that FMU's
    unpacked resources folder, and a worker would import the vehicle package from there
    instead of from the stable cache, and lose it when the folder goes. Workers start
    without such entries; the FMU's own loader puts the stable cache back.
    """
    try:
        return any(Path(entry).glob("*_pkg/fmi_support"))
    except OSError:
        return False


def _crashed(run: RunSpec, folder: str, metrics: Sequence[str], error: str) -> RunRecord:
    """Write and return the record of a run whose worker died (the client's side)."""
    record = RunRecord(run.run_id, dict(run.parameters), "crashed", error=error,
                       out_dir=folder, metrics={name: float("nan") for name in metrics})
    record.write()
    return record


def _crash_message(exc: BaseException) -> str:
    from distributed import KilledWorker

    if isinstance(exc, KilledWorker):
        return ("worker process died while running this point (segfault, os._exit or "
                f"memory limit): {exc}")
    return f"{type(exc).__name__}: {exc}"


class _Progress:
    """A rich progress bar over runs, with the ok / failed / crashed counts."""

    def __init__(self, total: int, done: int, enabled: bool) -> None:
        self.counts = dict.fromkeys(STATUSES, 0)
        self._bar: Any = None
        if not enabled:
            return
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._bar = Progress(TextColumn("[bold]sweep"), BarColumn(), MofNCompleteColumn(),
                             TextColumn("{task.fields[counts]}"), TimeElapsedColumn(),
                             TimeRemainingColumn())
        self._bar.start()
        self._task = self._bar.add_task("sweep", total=total, completed=done,
                                        counts=f"({done} done before)" if done else "")

    def advance(self, status: str) -> None:
        self.counts[status] += 1
        if self._bar is not None:
            text = ", ".join(f"{n} {s}" for s, n in self.counts.items() if n)
            self._bar.update(self._task, advance=1, counts=text)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None


def summary_rows(records: Sequence[RunRecord], axes: Sequence[str],
                 metrics: Sequence[str]) -> list[dict[str, Any]]:
    """One flat row per run: id, parameters, status, error, metrics, wall time, folder."""
    rows = []
    for r in records:
        row: dict[str, Any] = {"run_id": r.run_id}
        row.update({a: r.parameters.get(a) for a in axes})
        row.update(status=r.status, error=r.error)
        for m in metrics:
            value = r.metrics.get(m, float("nan"))
            row[m] = float("nan") if value is None else value
        row.update(wall_time=r.wall_time, out_dir=r.out_dir)
        rows.append(row)
    return rows


def write_summary(records: Sequence[RunRecord], out: Path, axes: Sequence[str],
                  metrics: Sequence[str]) -> dict[str, str]:
    """Write ``summary.csv`` (and ``summary.parquet`` when pyarrow is installed)."""
    import csv

    rows = summary_rows(records, axes, metrics)
    columns = ["run_id", *axes, "status", "error", *metrics, "wall_time", "out_dir"]
    path = out / SUMMARY_CSV
    with open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ("" if isinstance(v, float) and math.isnan(v) else v)
                             for k, v in row.items()})
    files = {"summary_csv": str(path)}
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ModuleNotFoundError:
        return files
    table = pa.table({c: [row[c] for row in rows] for c in columns})
    pq.write_table(table, out / SUMMARY_PARQUET)
    files["summary_parquet"] = str(out / SUMMARY_PARQUET)
    return files
