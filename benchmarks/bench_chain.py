"""The super-element through the whole chain (issue 14): real-time factor and where the time goes.

Runs ``scenarios/ditch_superelement.toml`` (vehicle FMU + ``m113`` power train + driver +
master, Gauss–Seidel at the scenario's 1 ms macro step, results written to a CSV file as in
``cosim run``) for ``--seconds`` of simulated time. Per macro step it prints:

* the chain's time and real-time factor (step loop only, start-up excluded);
* the model's own time inside the FMU (``TrackedVehicle._step``, i.e. ``Vehicle.step``: the
  compiled kernel plus the model's Python), timed in the same run;
* the overhead = chain − model: the master, the power train, the driver, the FMU calls and
  the results file;
* the split by component as the master times it (wall clock: each component's
  calls, one ``exchange`` a step or the three; the vehicle FMU's include the model) and the master's
  own share with the results file (the rest).

The chain and the model are timed in process CPU time (fairer than the wall clock on a
shared machine); the split is in wall time, so read it as shares.

``--compare`` runs the chain in six cases, interleaved, ``--repeat`` times each, and prints
them side by side with their ratios: ``fast`` (everything on), ``3 calls`` (the master's
set_inputs/do_step/get_outputs per component instead of one ``exchange`` call each and the
leaner fixed-step loop, ``ONE_CALL`` of :mod:`cosim.master.algorithms` off), ``py pass`` (also
the power train's Python pass instead of its compiled one, ``COMPILED_PASS`` of
:mod:`cosim.components.iosystem` off), ``csv here`` (also the results rows
formatted in this process, ``BACKGROUND`` of :mod:`cosim.master.observers` off), ``library``
(also the FMU through its shared library, ``IN_PROCESS`` of :mod:`cosim.components.fmu` off)
and ``standard`` (also ``FAST_ACCESS`` of :mod:`fmus.fmi_support.guard` and of
:mod:`cosim.components.fmu` off). The results helper process's CPU time is printed apart: it
runs beside the chain, on another core when there is one.

``--split`` runs the fast case once more with every component call, the results file and
the model timed in thread CPU time, and prints the CPU split per macro step: each
component's calls (``exchange`` and, in the refresh, ``outputs_for``; the three calls with
``ONE_CALL`` off; the vehicle less the model: the FMU wrapper and the slave's checks), the
results file, the model, and the master's own (the rest). The
probe's own clock reads (about a dozen a step) land in the parts, so read them as shares.

    .venv/bin/python benchmarks/bench_chain.py [--seconds 2] [--repeat 3] [--compare] [--split]

Warm caches assumed (run ``cosim run scenarios/ditch_superelement.toml`` once first).
"""

from __future__ import annotations

import argparse
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SCENARIO = ROOT / "scenarios" / "ditch_superelement.toml"


class _CpuClock:
    """Observer: process CPU time from the first to the last communication point [s]."""

    def start(self, labels, units, t0) -> None:
        self.first = self.last = None

    def record(self, t: float, values: np.ndarray) -> None:
        now = time.process_time()
        if self.first is None:
            self.first = now
        self.last = now

    def finish(self, result) -> None:
        pass


def _scenario(seconds: float):
    from cosim.scenario import load_scenario

    return load_scenario(SCENARIO, overrides=[f"master.stop_time={seconds}",
                                              "plots.enabled=false", "plots.replay=false",
                                              "plots.animation=false"])


def run_chain(seconds: float, split: bool = False) -> dict:
    """One chain run; wall time per macro step and per component [s]; with ``split``, also
    thread CPU time per component call, results file and model (``"split"``) [s]."""
    from cosim import run as run_module
    from cosim.master.observers import CsvWriter

    scenario = _scenario(seconds)
    with tempfile.TemporaryDirectory(prefix="bench_chain_") as tmp:
        out = Path(tmp)
        (out / run_module.TERRAIN_FILE).write_text(run_module.terrain_file_text(scenario))
        comps = run_module.system_components(scenario, out, run_module.vehicle_from_fmu)
        master = run_module.system_master(scenario, comps)
        w = master.wiring
        master.observers.append(CsvWriter(out / "results.csv", every=1,
                                          strings=w.string_labels))
        cpu = _CpuClock()
        master.observers.append(cpu)
        parts: dict[str, float] = {}
        if split:
            from cosim.master import algorithms

            # the calls the master makes: one a step (and one in the refresh) or three
            calls = (("exchange", "outputs_for") if algorithms.ONE_CALL and master.stepper.plain
                     else ("set_inputs", "do_step", "get_outputs"))
            for comp in comps:
                for attr in calls:
                    _time_calls(comp, attr, parts, comp.name)
            _time_calls(master.observers[-2], "record", parts, "results file")
        model = _ModelClock(time.thread_time if split else time.process_time)
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        try:
            result = master.run(seconds)
        finally:
            model.close()
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        helper = (after.ru_utime + after.ru_stime) - (children.ru_utime + children.ru_stime)
        if not result.ok:
            raise SystemExit(f"chain run failed: {result.error}")
        alone = master_alone(scenario, comps, seconds) if split else 0.0
        n = result.macro_steps
        loop = result.wall_time - result.init_time
        return {"steps": n, "per_step": (cpu.last - cpu.first) / n, "wall_per_step": loop / n,
                "model": model.cpu / n, "helper": helper / n,
                "components": {k: v / n for k, v in result.component_time.items()},
                "split": {k: v / n for k, v in parts.items()}, "master alone": alone,
                "scenario": scenario}


def _time_calls(obj: object, attr: str, into: dict[str, float], key: str) -> None:
    """Wrap ``obj.attr`` so that its thread CPU time adds to ``into[key]`` [s] and its calls
    to ``into[key + " calls"]``."""
    clock, original = time.thread_time, getattr(obj, attr)
    calls = key + " calls"

    def timed(*args):
        c0 = clock()
        try:
            return original(*args)
        finally:
            into[key] = into.get(key, 0.0) + clock() - c0
            into[calls] = into.get(calls, 0) + 1

    setattr(obj, attr, timed)


def master_alone(scenario, components, seconds: float) -> float:
    """The master's own CPU time per macro step [s]: the chain's components, ports, wiring
    and algorithm, each component replaced by one whose calls do nothing (its outputs a
    constant vector), the same observers as the chain (a results file)."""
    from cosim import run as run_module
    from cosim.components.base import Component
    from cosim.master.observers import CsvWriter

    class Noop(Component):
        def __init__(self, real: Component) -> None:
            super().__init__(real.name)
            self._set_ports(list(real.ports))
            self._y = np.zeros(len(real.outputs))

        def initialise(self, t0: float) -> None:
            pass

        def set_inputs(self, values: np.ndarray) -> None:
            self._u = values

        def do_step(self, t: float, h: float) -> None:
            pass

        def get_outputs(self) -> np.ndarray:
            return self._y.copy()

    master = run_module.system_master(scenario, [Noop(c) for c in components])
    with tempfile.TemporaryDirectory(prefix="bench_chain_") as tmp:
        master.observers.append(CsvWriter(Path(tmp) / "results.csv", every=1,
                                          strings=master.wiring.string_labels))
        cpu = _CpuClock()
        master.observers.append(cpu)
        result = master.run(seconds)
        return (cpu.last - cpu.first) / result.macro_steps


def _probe_cost(n: int = 20000) -> tuple[float, float]:
    """What :func:`_time_calls` adds to one call [s]: inside the timed window (counted in the
    part) and outside it (counted in the caller), from a wrapped and a bare no-op."""

    class Noop:
        def call(self, *args):
            return None

    bare, wrapped, parts = Noop(), Noop(), {}
    _time_calls(wrapped, "call", parts, "noop")
    clock = time.thread_time
    c0 = clock()
    for _ in range(n):
        bare.call(0)
    c1 = clock()
    for _ in range(n):
        wrapped.call(0)
    c2 = clock()
    inside = parts["noop"] / n
    return inside, max(0.0, (c2 - c1 - (c1 - c0)) / n - inside)


class _ModelClock:
    """Times the model inside the vehicle FMU: ``TrackedVehicle._step`` or ``_step_values``
    (the Vehicle API's step: compiled kernel plus the model's own Python), process CPU time
    [s]."""

    def __init__(self, clock=time.process_time) -> None:
        self.cpu, self.patched, self.clock = 0.0, [], clock
        # the FMU may run its own copy of the package: wrap every loaded copy of the slave
        for name, module in list(sys.modules.items()):
            if name.endswith("tracked_vehicle.fmu.slave"):
                self._wrap(module.TrackedVehicle)

    def _wrap(self, cls: type) -> None:
        # the dict step and, where the slave has it, the vector step (the one it takes)
        for attr in ("_step", "_step_values"):
            if hasattr(cls, attr):
                self._wrap_one(cls, attr)

    def _wrap_one(self, cls: type, attr: str) -> None:
        clock, original = self.clock, getattr(cls, attr)

        def timed(slave, t, dt, inputs):
            c0 = clock()
            try:
                return original(slave, t, dt, inputs)
            finally:
                self.cpu += clock() - c0

        setattr(cls, attr, timed)
        self.patched.append((cls, attr, original))

    def close(self) -> None:
        for cls, attr, original in self.patched:
            setattr(cls, attr, original)


def _set_fast(on: bool, in_process: bool | None = None, background: bool | None = None,
              compiled: bool | None = None, one_call: bool | None = None) -> None:
    from cosim.components import fmu, iosystem
    from cosim.master import algorithms, observers

    algorithms.ONE_CALL = on if one_call is None else one_call
    iosystem.COMPILED_PASS = on if compiled is None else compiled
    fmu.FAST_ACCESS = on
    fmu.IN_PROCESS = on if in_process is None else in_process
    observers.BACKGROUND = on if background is None else background
    for name, module in list(sys.modules.items()):  # every copy of the slave core loaded
        if name.endswith("fmi_support.guard"):
            module.FAST_ACCESS = on  # type: ignore[attr-defined]


#: What each case of ``--compare`` switches on: (fast access, in-process FMU path, results
#: rows formatted by the helper process, the power train's compiled pass, one call per
#: component and macro step).
CASES = {"fast": (True, True, True, True, True), "3 calls": (True, True, True, True, False),
         "py pass": (True, True, True, False, False),
         "csv here": (True, True, False, False, False),
         "library": (True, False, False, False, False),
         "standard": (False, False, False, False, False)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated time [s]")
    parser.add_argument("--repeat", type=int, default=3, help="runs per case (median shown)")
    parser.add_argument("--compare", action="store_true",
                        help="fast FMU paths on and off, interleaved")
    parser.add_argument("--split", action="store_true",
                        help="also one run with the CPU time split by component call")
    args = parser.parse_args()
    cases = tuple(CASES) if args.compare else ("fast",)
    first = run_chain(args.seconds)  # warm-up
    dt = first["scenario"].master.macro_step
    runs: dict[str, list[dict]] = {c: [] for c in cases}
    for _ in range(args.repeat):
        for case in cases:
            _set_fast(*CASES[case])
            runs[case].append(run_chain(args.seconds))
    _set_fast(True)
    m = statistics.median(r["model"] for case in cases for r in runs[case])
    print(f"super-element ditch chain, {first['steps']} macro steps of {dt * 1e3:g} ms, "
          f"median of {args.repeat} (interleaved)")
    print(f"  the model in the FMU (TrackedVehicle._step): {m * 1e6:7.1f} us/step = "
          f"{dt / m:6.1f}x real time")
    per = {}
    for case in cases:
        r = sorted(runs[case], key=lambda x: x["per_step"])[len(runs[case]) // 2]
        per[case] = r["per_step"]
        comp = r["components"]
        spread = [x["per_step"] * 1e6 for x in runs[case]]
        print(f"  chain [{case:8s}]: {r['per_step'] * 1e6:7.1f} us/step = "
              f"{dt / r['per_step']:6.1f}x real time; overhead "
              f"{(r['per_step'] - r['model']) * 1e6:6.1f} us/step (runs {min(spread):.0f}-"
              f"{max(spread):.0f} us)")
        master_own = r["wall_per_step"] - sum(comp.values())
        parts = ", ".join(f"{k} {v * 1e6:.1f}" for k, v in comp.items())
        print(f"      wall split (us/step): {parts}, master and results file "
              f"{master_own * 1e6:.1f} (wall {r['wall_per_step'] * 1e6:.1f}); results "
              f"helper process CPU {r['helper'] * 1e6:.1f}")
    if args.split:
        _set_fast(True)
        r = run_chain(args.seconds, split=True)
        inside, outside = _probe_cost()
        n = r["steps"]
        # each part less the probe's cost inside its windows; the probe's cost outside them
        # is in the caller's part: the master's, or the vehicle's for the model's window
        parts = {k: v - r["split"][k + " calls"] * inside
                 for k, v in r["split"].items() if not k.endswith(" calls")}
        probe_calls = sum(v for k, v in r["split"].items() if k.endswith(" calls")) / n
        model = r["model"] - inside
        parts["vehicle"] -= r["model"] + outside
        loop = r["per_step"]
        master = loop - sum(r["split"][k] for k in parts) - probe_calls * outside
        rows = [("driver", parts["driver"]), ("power train", parts["powertrain"]),
                ("vehicle FMU wrapper and the slave's checks", parts["vehicle"]),
                ("results file", parts["results file"]), ("master (the rest)", master),
                ("model (TrackedVehicle._step)", model)]
        probe = loop - sum(v for _, v in rows)
        print(f"  CPU split of one [fast] run, thread CPU time less the probe's own "
              f"({inside * 1e6:.2f} + {outside * 1e6:.2f} us a timed call, {probe * 1e6:.1f} "
              f"us/step in all; chain {loop * 1e6:.1f} us/step with it), us/step:")
        print("      " + ", ".join(f"{k} {v * 1e6:.1f}" for k, v in rows))
        print(f"      the master alone (the chain's wiring, components that do nothing, the "
              f"results file): {r['master alone'] * 1e6:.1f} us/step")
    if args.compare:
        for other in tuple(CASES)[1:]:
            print(f"  {other} / fast per step: {per[other] / per['fast']:.2f}; overhead "
                  f"{other} / fast: {(per[other] - m) / (per['fast'] - m):.2f}")


if __name__ == "__main__":
    main()
