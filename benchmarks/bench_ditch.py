"""The detailed ditch main job through the whole chain (issue 14): real-time factor and split.

Part 1, the chain: ``scenarios/ditch_detailed.toml`` (the README's main job: detailed M113
over the paper's ditch, vehicle FMU + ``m113`` power train + driver + master, Gauss–Seidel at
1 ms, results written to a CSV file and the pose file for the replay, as ``cosim run`` does)
for ``--seconds`` of simulated time. Process CPU time, start-up excluded, split into:

* the compiled sub-step loop (``system.advance``, all internal steps of a macro step), on
  level ground (t < ``LEVEL_END``) and over the ditch (the tracks between the walls);
* the vehicle's Python per macro step: inputs, outputs (``_compute_outputs``, or the
  compiled ``step_outputs`` where the tree has it; rut outputs included), the pose
  recorder, the FMU's get/set and ``do_step`` wrappers;
* the power train and the driver (their set/step/get calls);
* the master's own work and the results file (``CsvWriter.record``, timed alone).

Part 2, the kernels (``--kernels``): an in-process detailed vehicle on the same ground is
driven over the ditch; at states every 20 ms each kernel of one internal step is timed on
its own in a compiled loop (CPU time, best of repeats; on borrowed views of the arrays, as
the sub-step loop runs them, where the tree has ``borrow.py``), and the medians over the level and
the ditch phases are printed: rotations, pins and hubs, torsion bars and stops, springs,
wheel contacts, sprocket teeth, the soil (terrain rays + soil law + ground memory), the rays
alone (with their surface evaluations), the integrator.

    .venv/bin/python benchmarks/bench_ditch.py [--seconds 3] [--repeat 1] [--kernels]
    .venv/bin/python benchmarks/bench_ditch.py --seconds 3 --repeat 2 --compare

``--compare`` runs the chain with the in-process FMU path and the results helper process on
and off (the FMU through its shared library, rows formatted in this process), interleaved.

Warm caches assumed (run ``cosim run scenarios/ditch_detailed.toml`` once first). To compare
two trees, run this file from each, interleaved (``--repeat 1`` several times in turn).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import types
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SCENARIO = ROOT / "scenarios" / "ditch_detailed.toml"
LEVEL_END = 0.75
"""Simulated time before the sprockets reach the near wall (x = 6 m, 5 m/s) [s]."""
DITCH = (0.9, 2.5)
"""Simulated time span with track on both walls' sides of the ditch [s]."""


class _Cpu:
    """Accumulates process CPU time of wrapped callables, per name [s]."""

    def __init__(self) -> None:
        self.total: dict[str, float] = {}
        self._undo: list[tuple[object, str, object]] = []

    def wrap(self, owner: object, attr: str, name: str, per_step: list | None = None) -> None:
        original = getattr(owner, attr)
        clock, total = time.process_time, self.total
        total.setdefault(name, 0.0)

        def timed(*args, **kwargs):
            c0 = clock()
            try:
                return original(*args, **kwargs)
            finally:
                spent = clock() - c0
                total[name] += spent
                if per_step is not None:
                    per_step.append(spent)

        setattr(owner, attr, timed)
        self._undo.append((owner, attr, original))

    def close(self) -> None:
        for owner, attr, original in reversed(self._undo):
            setattr(owner, attr, original)


class _StepClock:
    """Observer: process CPU time at each communication point [s]; calls ``on_start`` first
    (components are initialised by then)."""

    def __init__(self, on_start) -> None:
        self.on_start = on_start

    def start(self, labels, units, t0) -> None:
        self.on_start()
        self.cpu: list[float] = []
        self.t: list[float] = []

    def record(self, t: float, values: np.ndarray) -> None:
        self.cpu.append(time.process_time())
        self.t.append(t)

    def finish(self, result) -> None:
        pass


def _modules(suffix: str) -> list[types.ModuleType]:
    """Every loaded copy of a module (the FMU runs its own copy of the package)."""
    return [m for n, m in list(sys.modules.items()) if n.endswith(suffix)]


def run_chain(seconds: float) -> dict:
    """One chain run of the main job; CPU time per macro step, in total and by part [s]."""
    from cosim import run as run_module
    from cosim.master import algorithms
    from cosim.master.observers import CsvWriter
    from cosim.scenario import load_scenario

    scenario = load_scenario(SCENARIO, overrides=[f"master.stop_time={seconds}",
                                                  "plots.enabled=false"])
    with tempfile.TemporaryDirectory(prefix="bench_ditch_") as tmp:
        out = Path(tmp)
        (out / run_module.TERRAIN_FILE).write_text(run_module.terrain_file_text(scenario))
        comps = run_module.system_components(scenario, out, run_module.vehicle_from_fmu)
        master = run_module.system_master(scenario, comps)
        csv = CsvWriter(out / "results.csv", every=scenario.outputs.decimation,
                        strings=master.wiring.string_labels)
        cpu, advance_steps = _Cpu(), []

        def wrap_model() -> None:  # the FMU loads its copy of the package at instantiation
            for slave in _modules("tracked_vehicle.fmu.slave"):
                cpu.wrap(slave.TrackedVehicle, "_step", "vehicle model + recorder")
                if hasattr(slave.TrackedVehicle, "_step_values"):  # the vector step
                    cpu.wrap(slave.TrackedVehicle, "_step_values", "vehicle model + recorder")
                cpu.wrap(slave.TrackedVehicle, "_record", "pose recorder")
            for model in _modules("tracked_vehicle.detailed.model"):
                # the packed call (this tree) or the call with every array (older trees)
                call = "advance_packed" if hasattr(model, "advance_packed") else "advance"
                cpu.wrap(model, call, "compiled sub-steps (advance)", advance_steps)
                cpu.wrap(model.DetailedVehicle, "_compute_outputs", "outputs (incl. rut)")
                if hasattr(model, "step_outputs"):  # the step's outputs in one compiled call
                    cpu.wrap(model, "step_outputs", "outputs (incl. rut)")
            cpu.wrap(csv, "record", "results file")

        clock = _StepClock(wrap_model)
        master.observers[:0] = [clock]
        master.observers.append(csv)
        # the master times each component's calls with time.perf_counter: CPU time instead
        real_time = algorithms.time
        algorithms.time = types.SimpleNamespace(perf_counter=time.process_time)
        try:
            result = master.run(seconds)
        finally:
            algorithms.time = real_time
            cpu.close()
        if not result.ok:
            raise SystemExit(f"chain run failed: {result.error}")
    n = result.macro_steps
    chain = clock.cpu[-1] - clock.cpu[0]
    t = np.array(clock.t[1:])
    adv = np.array(advance_steps[-len(t):]) if advance_steps else np.zeros_like(t)
    level, ditch = t < LEVEL_END, (t > DITCH[0]) & (t < DITCH[1])
    per = {k: v / n for k, v in cpu.total.items()}
    comp = {k: v / n for k, v in result.component_time.items()}
    return {"steps": n, "macro_step": scenario.master.macro_step, "chain": chain / n,
            "parts": per, "components": comp,
            "advance_level": float(adv[level].mean()) if level.any() else float("nan"),
            "advance_ditch": float(adv[ditch].mean()) if ditch.any() else float("nan")}


def print_chain(runs: list[dict]) -> None:
    """The median run's split, us per macro step and shares of the chain."""
    r = sorted(runs, key=lambda x: x["chain"])[len(runs) // 2]
    dt, c = r["macro_step"], r["chain"]
    p, comp = r["parts"], r["components"]
    vehicle_call = comp.get("vehicle", 0.0)
    model = p["vehicle model + recorder"]
    adv = p["compiled sub-steps (advance)"]
    outputs, rec, csv = p["outputs (incl. rut)"], p["pose recorder"], p["results file"]
    rows = [
        ("compiled sub-steps (advance), all", adv),
        ("  of which level ground (per step there)", r["advance_level"]),
        ("  of which over the ditch (per step there)", r["advance_ditch"]),
        ("vehicle outputs in Python (incl. rut outputs)", outputs),
        ("pose recorder (replay file)", rec),
        ("vehicle step's other Python (inputs, checks)", model - adv - outputs - rec),
        ("FMU wrapper: get/set, do_step around the model", vehicle_call - model),
        ("power train (m113)", comp.get("powertrain", 0.0)),
        ("driver", comp.get("driver", 0.0)),
        ("results file (CsvWriter.record)", csv),
        ("master, the rest", c - sum(comp.values()) - csv),
    ]
    spread = [x["chain"] * 1e6 for x in runs]
    print(f"detailed ditch chain, {r['steps']} macro steps of {dt * 1e3:g} ms, median of "
          f"{len(runs)} (runs {min(spread):.0f}-{max(spread):.0f} us/step)")
    print(f"  chain: {c * 1e6:7.1f} us per macro step = {dt / c:5.2f}x real time (CPU)")
    for name, v in rows:
        share = "" if name.startswith("  ") else f"{100 * v / c:5.1f} %"
        print(f"  {name:50s} {v * 1e6:8.1f} us  {share}")
    print(json.dumps({"chain_us": c * 1e6, "rtf": dt / c}))


def _chain_paths(on: bool) -> None:
    """The in-process FMU path and the results helper process on or off (issue 14)."""
    from cosim.components import fmu
    from cosim.master import observers

    fmu.IN_PROCESS = on
    observers.BACKGROUND = on


def compare_chain(seconds: float, repeat: int) -> None:
    """The chain with its fast paths on ("fast") and off ("library": the FMU's shared library,
    rows formatted in this process), interleaved, ``repeat`` runs each; the median runs'
    splits and their ratio. The results helper's CPU time (another process) is not in the
    chain's figure; it is printed apart."""
    import resource

    runs: dict[str, list[dict]] = {"fast": [], "library": []}
    helper: dict[str, list[float]] = {"fast": [], "library": []}
    for _ in range(repeat):
        for case in runs:
            _chain_paths(case == "fast")
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            r = run_chain(seconds)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            runs[case].append(r)
            helper[case].append((after.ru_utime + after.ru_stime - before.ru_utime
                                 - before.ru_stime) / r["steps"])
    _chain_paths(True)
    for case, rs in runs.items():
        print(f"[{case}]  results helper process CPU {np.median(helper[case]) * 1e6:.1f} us "
              "per macro step (beside the chain)")
        print_chain(rs)
    f, lib = (sorted(x["chain"] for x in runs[c])[len(runs[c]) // 2] for c in runs)
    print(f"library / fast per macro step: {lib / f:.3f}")


def kernel_breakdown(seconds: float = 2.6, every: float = 0.02, repeats: int = 30) -> None:
    """Median cost of each kernel of one internal step, level ground against the ditch."""
    from _timing import per_iteration_us
    from numba import njit

    from cosim.scenario import load_scenario
    from fmus.tracked_vehicle import rigid
    from fmus.tracked_vehicle.detailed.dynamics import contacts, elements, ground
    from fmus.tracked_vehicle.terrain import kernel as tk
    from fmus.tracked_vehicle.terrain.spec import load_terrain
    from fmus.tracked_vehicle.vehicle import VehicleOptions, create_vehicle

    try:  # the sub-step loop works on borrowed views (no reference counts): time them so
        from fmus.tracked_vehicle.borrow import borrowed
    except ImportError:  # an older tree: the arrays as they are
        @njit
        def borrowed(value):
            return value

    scenario = load_scenario(SCENARIO)
    terrain = load_terrain(scenario.terrain.file)
    veh = create_vehicle(VehicleOptions(soil=scenario.soil.name, terrain=terrain,
                                        initial_speed=scenario.vehicle.initial_speed))
    m, b, wk = veh.model, veh.bodies, veh.work

    @njit
    def k_rot(n, q, w, wk):
        q, w, wk = borrowed((q, w, wk))
        for _ in range(n):
            rigid.rotation_matrices(q, wk.rot)
            rigid.world_omegas(wk.rot, w, wk.ww)

    @njit
    def k_bush(n, m, r, v, wk):
        m, r, v, wk = borrowed((m, r, v, wk))
        for _ in range(n):
            elements.bushings(m.bu_body, m.bu_pa, m.bu_pb, m.bu_k, m.bu_c, m.bu_free, r,
                              wk.rot, v, wk.ww, wk.force, wk.torque, wk.bu_acc, wk.bu_stretch)

    @njit
    def k_rsda(n, m, wk, rx):
        m, wk, rx = borrowed((m, wk, rx))
        for _ in range(n):
            elements.rsda(m.rs_body, m.rs_axis, m.rs_ua, m.rs_ub, m.rs_t0, m.rs_k, m.rs_c,
                          m.rs_fric, m.rs_wreg, m.rs_table, m.rs_lo, m.rs_hi, m.rs_klo,
                          m.rs_khi, m.rs_cstop, m.tab_x, m.tab_y, m.tab_off, wk.rot, wk.ww,
                          wk.torque, rx, wk.rs_angle, wk.rs_rate, False)

    @njit
    def k_tsda(n, m, r, v, wk, tx):
        m, r, v, wk, tx = borrowed((m, r, v, wk, tx))
        for _ in range(n):
            elements.tsda(m.ts_body, m.ts_pa, m.ts_pb, m.ts_f0, m.ts_k, m.ts_l0, m.ts_c,
                          m.ts_table, m.tab_x, m.tab_y, m.tab_off, r, wk.rot, v, wk.ww,
                          wk.force, wk.torque, tx, wk.ts_len, wk.ts_rate)

    @njit
    def k_wheels(n, m, r, v, wk):
        m, r, v, wk = borrowed((m, r, v, wk))
        for _ in range(n):
            contacts.wheel_contacts(
                m.wh_body, m.wh_side, m.wh_radius, m.wh_disc_offset, m.wh_disc_half_width,
                m.wh_guide_free, m.wh_guide_radius, m.wh_k, m.wh_c, m.wh_mu, m.wh_k_guide,
                m.wh_c_guide, m.wh_mu_guide, m.wh_reach, m.side_lo, m.side_hi, m.link_cp,
                m.link_guide, m.v_eps, m.wh_fric_h_over_m, r, wk.rot, v, wk.ww, wk.force,
                wk.torque, wk.wh_acc, wk.pen)

    @njit
    def k_sprockets(n, m, r, v, wk):
        m, r, v, wk = borrowed((m, r, v, wk))
        for _ in range(n):
            contacts.sprocket_contacts(
                m.sp_body, m.sp_n_teeth, m.sp_phase, m.sp_arc_centre_radius, m.sp_arc_radius,
                m.sp_tip_radius, m.sp_pin_radius, m.sp_rings, m.sp_half_width, m.sp_k,
                m.sp_c, m.sp_mu, m.sp_reach, m.side_lo, m.side_hi, m.link_pin, m.v_eps,
                m.sp_fric_h_over_m, r, wk.rot, v, wk.ww, wk.force, wk.torque, wk.sp_acc,
                wk.pen)

    @njit
    def k_ground(n, g, h, r, v, wk):
        g, r, v, wk = borrowed((g, r, v, wk))
        for _ in range(n):
            ground.ground_forces(g, h, r, v, wk.rot, wk.ww, wk.force, wk.torque)

    @njit
    def k_rays(n, pts, dirs, kind, params, grid, meta, out):
        pts, dirs, params, grid, meta, out = borrowed((pts, dirs, params, grid, meta, out))
        for _ in range(n):
            tk.rays_many(pts, dirs, kind, params, grid, meta, out)

    @njit
    def k_euler(n, h, r, q, v, w, mass, inertia, wk, fixed):
        r, q, v, w, mass, inertia, wk, fixed = borrowed((r, q, v, w, mass, inertia, wk, fixed))
        for _ in range(n):
            rigid.semi_implicit_euler(h, r, q, v, w, mass, inertia, wk.rot, wk.force,
                                      wk.torque, fixed)

    g0 = veh.ground
    kind, params, grid, meta = g0.kind, g0.params, g0.grid, g0.grid_meta

    def rays_of_state():
        rot = wk.rot[g0.links]
        pts = (b.r[g0.links][:, None, :]
               + np.einsum("lij,sj->lsi", rot, g0.sub_offsets)).reshape(-1, 3)
        dirs = np.repeat(rot[:, :, 2], g0.sub_offsets.shape[0], axis=0)
        facing = dirs[:, 2] > 0.2  # the soil kernel casts rays from facing links only
        return np.ascontiguousarray(pts[facing]), np.ascontiguousarray(dirs[facing])

    def best(f, *args) -> float:
        return per_iteration_us(f, *args, repeats=repeats)

    samples: dict[str, list[tuple[float, float]]] = {}
    torque = {"sprocket_torque_left": 0.0, "sprocket_torque_right": 0.0}
    n_steps = round(every / 1e-3)
    t = 0.0
    while t < seconds:
        for _ in range(n_steps):
            out = veh.step(1e-3, torque)
            u = 2000.0 + 8000.0 * (5.0 - out["speed"])  # hold about 5 m/s
            torque = {"sprocket_torque_left": u, "sprocket_torque_right": u}
        t = veh.time
        # copies: the kernels write forces and state; time them on a throw-away state
        r, q, v, w = b.r.copy(), b.q.copy(), b.v.copy(), b.w.copy()
        g = veh.ground._replace(state=veh.ground.state.copy())
        rigid.rotation_matrices(q, wk.rot)
        rigid.world_omegas(wk.rot, w, wk.ww)
        pts, dirs = rays_of_state()
        ray_out = np.zeros((pts.shape[0], 8))
        tk.rays_many(pts, dirs, kind, params, grid, meta, ray_out)
        h = veh.internal_step
        zero = wk._replace(force=np.zeros_like(wk.force), torque=np.zeros_like(wk.torque))
        cost = {
            "rotations, world angular velocities": best(k_rot, q, w, wk),
            "pins and hubs (bushings)": best(k_bush, m, r, v, wk),
            "torsion bars, stops, dampers (RSDA)": best(k_rsda, m, wk, veh.rs_extra),
            "springs, tensioner (TSDA)": best(k_tsda, m, r, v, wk, veh.ts_extra),
            "wheel, idler, roller contacts": best(k_wheels, m, r, v, wk),
            "sprocket teeth": best(k_sprockets, m, r, v, wk),
            "soil: rays + law + memory (per evaluation)": best(k_ground, g, 2 * h, r, v, wk),
            "  terrain rays alone (facing sub-areas)": best(
                k_rays, pts, dirs, kind, params, grid, meta, ray_out),
            "  surface evaluations per ray (mean)": float(ray_out[:, 7].mean()),
            # on zero forces: the bodies coast, the state stays finite however long timed
            "integrator (semi-implicit Euler)": best(k_euler, h, r, q, v, w, b.mass,
                                                     b.inertia, zero, veh.fixed),
        }
        for k, val in cost.items():
            samples.setdefault(k, []).append((t, val))
    print(f"kernels of one internal step (h = {veh.internal_step * 1e6:.1f} us), "
          f"best of {repeats} at each state, median over states [us]")
    print(f"  {'':50s} {'level':>8s} {'ditch':>8s}")
    for k, rows in samples.items():
        tt = np.array([x[0] for x in rows])
        vv = np.array([x[1] for x in rows])
        lv = np.median(vv[tt < LEVEL_END])
        dv = np.median(vv[(tt > DITCH[0]) & (tt < DITCH[1])])
        print(f"  {k:50s} {lv:8.2f} {dv:8.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="simulated time [s]")
    parser.add_argument("--repeat", type=int, default=1, help="chain runs (median shown)")
    parser.add_argument("--kernels", action="store_true", help="also the kernel breakdown")
    parser.add_argument("--no-chain", action="store_true", help="skip the chain runs")
    parser.add_argument("--compare", action="store_true",
                        help="the chain's fast paths (in-process FMU, results helper) on and "
                        "off, interleaved")
    args = parser.parse_args()
    if args.compare:
        compare_chain(args.seconds, args.repeat)
    elif not args.no_chain:
        print_chain([run_chain(args.seconds) for _ in range(args.repeat)])
    if args.kernels:
        kernel_breakdown()


if __name__ == "__main__":
    main()
