"""Bit-identity probe of the super-element model: run it under two trees and compare (issue 14).

Runs the super-element M113 on the paper's ditch (from 4.3 m, over the near wall), on level
ground and onto the clay patch (from 7.6 m: the front wheels reach it), on LETE sand, heavy
clay and asphalt, each with the paper's per-contact ground
and with the ground memory: 300 macro steps of 1 ms (driven, one brake on late, a drawbar
load), then 20 of 5 ms (several internal steps a call). It saves every step's output vector
(``step_values``), every tenth step's output dict (``step``, as a vector) and ``outputs()``,
the state image and diagnostics at the end, the outputs after a state restored from step 100
and run again to the end (must equal the first run's), and the rut outputs of the final
field read from a fresh vehicle given that state. Two trees give the same physics, to the last
bit, when ``--compare`` finds every array equal::

    PYTHONPATH=<tree A> .venv/bin/python benchmarks/superelement_identity_probe.py a.npz
    PYTHONPATH=<tree B> .venv/bin/python benchmarks/superelement_identity_probe.py b.npz
    .venv/bin/python benchmarks/superelement_identity_probe.py --compare a.npz b.npz

A difference prints each array that differs with its largest relative difference.
"""

from __future__ import annotations

import time

import numpy as np

SOILS = ("lete_sand", "heavy_clay_wes_25", "asphalt")
MEMORY = ("per_contact", "soil")
#: terrain and start (x, y) [m]: over the ditch's near wall, level ground, and onto a soft
#: patch (a soil table of two laws on asphalt: the points above the ground look their soil up)
TERRAINS = {"paper_ditch": (4.3, 0.0), "flat": (0.0, 0.0), "clay_patch": (7.6, 0.0)}
STEPS = 300
LONG_STEPS = 20
RESTORE_AT = 100


def _inputs(k: int) -> dict[str, float]:
    u = 2500.0 + 10.0 * k  # N.m
    return {"sprocket_torque_left": u, "sprocket_torque_right": 0.9 * u,
            "brake_torque_left": 0.0, "brake_torque_right": 50.0 if k > 200 else 0.0,
            "drawbar_force": 1000.0}


def _drive(veh, first: int, rows: list, dicts: list, outs: list) -> None:
    """Steps ``first`` .. the end of the run, appending their outputs."""
    names = veh.output_names
    for k in range(first, STEPS + LONG_STEPS):
        dt = 1e-3 if k < STEPS else 5e-3
        if k % 10 == 3:  # the dict face now and then
            d = veh.step(dt, _inputs(k))
            dicts.append([d[n] for n in names])
            rows.append(np.array(dicts[-1]))
        else:
            rows.append(veh.step_values(dt, _inputs(k)).copy())
        if k % 10 == 7:
            o = veh.outputs()
            outs.append([o[n] for n in names])


def run(out: str) -> None:
    """Run every case with the code on ``sys.path`` and save the arrays to ``out`` (.npz)."""
    import fmus
    from fmus.tracked_vehicle.terrain.spec import load_terrain
    from fmus.tracked_vehicle.vehicle import VehicleOptions, create_vehicle

    print("code:", fmus.__file__)
    res: dict[str, np.ndarray] = {}
    for terrain_name, start in TERRAINS.items():
        terrain = None if terrain_name == "flat" else load_terrain(terrain_name)
        for soil in SOILS:
            for memory in MEMORY:
                t0 = time.perf_counter()

                def make(soil=soil, memory=memory, terrain=terrain, start=start):
                    return create_vehicle(VehicleOptions(
                        fidelity="superelement", soil=soil, terrain=terrain,
                        initial_speed=5.0, initial_position=start, shear_memory=memory))

                veh = make()
                key = f"{terrain_name}__{soil}__{memory}"
                res[f"{key}__created"] = np.array(
                    [veh.outputs()[n] for n in veh.output_names])
                rows: list = []
                dicts: list = []
                outs: list = []
                names = veh.output_names
                for k in range(RESTORE_AT):
                    rows.append(veh.step_values(1e-3, _inputs(k)).copy())
                saved = veh.get_state()
                _drive(veh, RESTORE_AT, rows, dicts, outs)
                res[f"{key}__outputs"] = np.array(rows)
                res[f"{key}__dicts"] = np.array(dicts)
                res[f"{key}__outputs_calls"] = np.array(outs)
                final = veh.get_state()
                for name, a in final.arrays.items():
                    res[f"{key}__state__{name}"] = np.asarray(a)
                diag = veh.diagnostics()
                res[f"{key}__diag"] = np.array([diag[k] for k in sorted(diag)])
                # restore the step-100 state and run the rest again
                veh.set_state(saved)
                res[f"{key}__restored_outputs"] = np.array([veh.outputs()[n] for n in names])
                again: list = []
                _drive(veh, RESTORE_AT, again, [], [])
                res[f"{key}__rerun_equal"] = np.array(
                    [np.array_equal(np.array(again), np.array(rows[RESTORE_AT:]))])
                # a fresh vehicle given the final state: its outputs (rut of the field)
                fresh = make()
                fresh.set_state(final)
                res[f"{key}__fresh_outputs"] = np.array([fresh.outputs()[n] for n in names])
                x = rows[-1][names.index("x")]
                rut = rows[-1][names.index("rut_depth_left")]
                print(f"{key}: {time.perf_counter() - t0:.1f} s, x = {x:.4f} m, "
                      f"rut_depth_left = {rut:.5f} m, rerun equal "
                      f"{bool(res[f'{key}__rerun_equal'][0])}")
    np.savez(out, **res)


if __name__ == "__main__":
    from _identity import main

    main(run, __doc__)
