"""A sweep, serial against Dask distributed with 2 worker processes.

By default the shipped ditch sweep (``scenarios/sweeps/ditch_speed_fidelity.toml``: both
fidelities at 5 speeds, 5 s each), the sweep issue 14's goal names; ``--superelement-runs N``
runs N short super-element ditch runs instead (``--stop-time`` s each at N speeds), the case
where fixed costs weigh most. Both sides run the same points with the same run function and
the same built vehicle FMU, and both are timed from a fresh process start, so both pay Python
imports and kernel loading:

* serial: one fresh Python process runs the points one after the other
  (``execute_run`` in a loop), as a user running them by hand would;
* parallel: ``run_sweep`` on a fresh ``LocalCluster`` of ``--workers`` processes, timed
  from the call to the summary table (cluster start, worker imports, kernel loading).

A warm-up on a one-worker cluster (one run per fidelity) comes first so that numba's disk
cache holds the kernels of this FMU (compiling them would otherwise dominate whichever side
went first). The vehicle FMU is built once into a scratch folder, so edits to the sources by
someone else during the benchmark trigger no rebuild.

Run: ``.venv/bin/python benchmarks/bench_sweep.py [--sweep FILE | --superelement-runs 8
[--stop-time 5]] [--workers 2] [--fmu PATH]``. Prints both wall times and the ratio
serial / parallel (ideal: the worker count), and per round the runs' own wall time against
the time around them (process start, cluster start, imports, kernel loading): the loss of
each side.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


_T_START = time.perf_counter()
TIMES_FILE = "bench_times.json"


def timed_simulate(run, folder, vehicle_fmu: str, switch_interval: float = 0.0) -> None:
    """``simulate``, its wall, process CPU and thread CPU time written beside the run [s]
    (a worker's CPU share against its wall time tells waiting from work)."""
    from cosim.sweep.execute import simulate

    if switch_interval > 0.0:
        sys.setswitchinterval(switch_interval)
    w0, p0, t0 = time.perf_counter(), time.process_time(), time.thread_time()
    try:
        simulate(run, folder, vehicle_fmu=vehicle_fmu)
    finally:
        (Path(folder) / TIMES_FILE).write_text(json.dumps({
            "wall": time.perf_counter() - w0, "process": time.process_time() - p0,
            "thread": time.thread_time() - t0}))


def _times(folder: Path) -> dict[str, float]:
    """Sums over the runs under ``folder`` of :func:`timed_simulate`'s times [s]."""
    found = [json.loads(f.read_text()) for f in folder.rglob(TIMES_FILE)]
    return {k: sum(t[k] for t in found) for k in ("wall", "process", "thread")}


def _serial_child(sweep: str, fmu: str, out: str, switch_interval: str) -> None:
    """In a fresh process: run every point of the sweep one after the other; prints the
    runs' metrics, each run's wall time and the process's time to the end [s]."""
    from cosim.sweep import expand, load_sweep
    from cosim.sweep.execute import execute_run

    spec = load_sweep(sweep)
    run_function = functools.partial(timed_simulate, vehicle_fmu=fmu,
                                     switch_interval=float(switch_interval))
    records = [execute_run(r, str(Path(out) / r.run_id), spec.metrics, run_function)
               for r in expand(spec)]
    print(json.dumps({"metrics": [r["metrics"] if r["status"] == "ok" else r["error"]
                                  for r in records],
                      "walls": [r["wall_time"] for r in records],
                      "script": time.perf_counter() - _T_START}))


SHIPPED_SWEEP = REPO / "scenarios" / "sweeps" / "ditch_speed_fidelity.toml"


def _superelement_sweep(tmp: Path, runs: int, stop_time: float) -> Path:
    """A sweep file of ``runs`` super-element ditch runs at 3, 3.5, ... m/s."""
    speeds = [3.0 + 0.5 * i for i in range(runs)]
    sweep = tmp / "superelement_runs.toml"
    sweep.write_text(f'''base = "{REPO / 'scenarios' / 'ditch_superelement.toml'}"
set = ["master.stop_time={stop_time}", "plots.enabled=false", "plots.fft.enabled=false"]
metrics = ["metrics.mean_speed", "ride.absorbed_power@0.2"]
[[axis]]
key = ["vehicle.initial_speed", "driver.speed.points.0.1"]
values = {speeds}
''')
    return sweep


def _warm_up_spec(spec):
    """The sweep cut to one run per fidelity: an axis over the fidelity keeps its values,
    every other axis its first value."""
    from cosim.sweep.spec import Axis

    axes = tuple(a if any("fidelity" in k for k in a.keys) else Axis(a.keys, a.values[:1])
                 for a in spec.axes)
    return type(spec)(**{**spec.__dict__, "axes": axes})


def _same_metrics(a: dict[str, float], b: dict[str, float]) -> bool:
    """Whether two runs' metrics agree to 1e-12, timings (``summary.*``) left out."""
    keys = [k for k in a if not k.startswith("summary.")]
    return keys == [k for k in b if not k.startswith("summary.")] and all(
        a[k] == b[k] or abs(a[k] - b[k]) <= 1e-12 * abs(a[k]) or (a[k] != a[k] and b[k] != b[k])
        for k in keys)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sweep", type=Path, default=SHIPPED_SWEEP,
                        help="sweep file (default: the shipped ditch sweep)")
    parser.add_argument("--superelement-runs", type=int, default=0,
                        help="instead: this many short super-element ditch runs")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--stop-time", type=float, default=5.0,
                        help="with --superelement-runs: each run's simulated time [s]")
    parser.add_argument("--repeat", type=int, default=2,
                        help="alternate serial and parallel this often; best of each")
    parser.add_argument("--fmu", help="a vehicle FMU built from this tree (default: build "
                        "one into a scratch folder, compiling its kernels: minutes)")
    parser.add_argument("--switch-interval", type=float, default=0.0,
                        help="sys.setswitchinterval in each run's process [s] (0: Python's)")
    parser.add_argument("--serial-child", nargs=4, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.serial_child:
        _serial_child(*args.serial_child)
        return

    from cosim.sweep import expand, load_sweep, run_sweep
    from fmus.tracked_vehicle.fmu import build_fmu

    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp_name:
        tmp = Path(tmp_name)
        fmu = shutil.copyfile(args.fmu or build_fmu(tmp / "build"), tmp / "vehicle.fmu")
        sweep = (_superelement_sweep(tmp, args.superelement_runs, args.stop_time)
                 if args.superelement_runs else args.sweep.resolve())
        spec = load_sweep(sweep)
        n_runs = len(expand(spec))
        run_function = functools.partial(timed_simulate, vehicle_fmu=str(fmu),
                                         switch_interval=args.switch_interval)
        print(f"{sweep.name}: {n_runs} runs; {os.cpu_count()} cores, load average "
              f"{os.getloadavg()[0]:.2f}")

        t0 = time.perf_counter()
        run_sweep(_warm_up_spec(spec), tmp / "warmup", workers=1, run_function=run_function,
                  progress=False)
        print(f"warm-up (kernels compiled or loaded): {time.perf_counter() - t0:.1f} s")

        # alternated, so that a load spike from other users of the machine hits both sides
        t_serials, t_parallels = [], []
        for k in range(args.repeat):
            t0 = time.perf_counter()
            result = run_sweep(spec, tmp / f"parallel{k}", workers=args.workers,
                               run_function=run_function, progress=False)
            t_parallels.append(time.perf_counter() - t0)
            assert result.count("ok") == n_runs, [r.error for r in result.records]

            t0 = time.perf_counter()
            child = subprocess.run([sys.executable, __file__, "--serial-child", str(sweep),
                                    str(fmu), str(tmp / f"serial{k}"),
                                    str(args.switch_interval)],
                                   capture_output=True, text=True, check=True)
            t_serials.append(time.perf_counter() - t0)
            told = json.loads(child.stdout.strip().splitlines()[-1])
            serial = told["metrics"]
            print(f"  round {k + 1}: serial {t_serials[-1]:6.1f} s, parallel "
                  f"{t_parallels[-1]:6.1f} s (load average {os.getloadavg()[0]:.2f})")
            # where the time goes: the runs themselves against the fixed costs around them
            walls = [r.wall_time for r in result.records]
            print(f"    runs' own wall time: serial {sum(told['walls']):6.1f} s (the child's "
                  f"script ran {told['script']:.1f} s), parallel "
                  f"{sum(walls):6.1f} s over {args.workers} workers; parallel overhead "
                  f"{t_parallels[-1] - sum(walls) / args.workers:5.1f} s, serial "
                  f"{t_serials[-1] - sum(told['walls']):5.1f} s")
            for side, folder in (("serial", tmp / f"serial{k}"), ("parallel",
                                                                  tmp / f"parallel{k}")):
                t = _times(folder)
                print(f"    {side:8s} runs: wall {t['wall']:6.1f} s, process CPU "
                      f"{t['process']:6.1f} s, run thread CPU {t['thread']:6.1f} s")
        assert all(isinstance(m, dict) for m in serial), serial
        same = all(_same_metrics(m, r.metrics) for m, r in zip(serial, result.records,
                                                               strict=True))
        t_serial, t_parallel = min(t_serials), min(t_parallels)

        print(f"serial   (1 fresh process), best of {args.repeat}: {t_serial:7.1f} s")
        print(f"parallel (Dask LocalCluster, {args.workers} worker processes), best of "
              f"{args.repeat}: {t_parallel:7.1f} s")
        print(f"speed-up serial / parallel: {t_serial / t_parallel:.2f} "
              f"(ideal {args.workers}); identical results: {same}; "
              f"load average now {os.getloadavg()[0]:.2f}")
        # a round's two sides ran back to back: their ratio is the pair least moved by the
        # host's drift from round to round (seen here: the same serial runs 20 % apart)
        rounds = sorted(s / p for s, p in zip(t_serials, t_parallels, strict=True))
        print(f"per round (serial / parallel of the same round): "
              f"{', '.join(f'{r:.2f}' for r in rounds)}; median {statistics.median(rounds):.2f}")


if __name__ == "__main__":
    main()
