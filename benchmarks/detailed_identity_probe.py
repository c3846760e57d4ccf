"""Bit-identity probe of the detailed model: run it under two trees and compare (issue 14).

Runs the detailed M113 150 macro steps of 1 ms at the paper ditch's near wall (driven, one
brake on late, a drawbar load) on three soils (LETE sand, dry sand, heavy clay), each with the
paper's per-contact ground and with the ground memory, and saves every step's outputs, the
final state image and the diagnostics. Two trees give the same physics, to the last bit, when
``--compare`` finds every array equal::

    PYTHONPATH=<tree A> .venv/bin/python benchmarks/detailed_identity_probe.py a.npz
    PYTHONPATH=<tree B> .venv/bin/python benchmarks/detailed_identity_probe.py b.npz
    .venv/bin/python benchmarks/detailed_identity_probe.py --compare a.npz b.npz

A difference prints each array that differs with its largest relative difference.
"""

from __future__ import annotations

import time

import numpy as np

SOILS = ("lete_sand", "dry_sand_lll", "heavy_clay_wes_25")
MEMORY = ("per_contact", "soil")
STEPS = 150


def run(out: str) -> None:
    """Run every case with the code on ``sys.path`` and save the arrays to ``out`` (.npz)."""
    import fmus
    from fmus.tracked_vehicle.terrain.spec import load_terrain
    from fmus.tracked_vehicle.vehicle import VehicleOptions, create_vehicle

    print("code:", fmus.__file__)
    terrain = load_terrain("paper_ditch")
    res: dict[str, np.ndarray] = {}
    for soil in SOILS:
        for memory in MEMORY:
            t0 = time.perf_counter()
            veh = create_vehicle(VehicleOptions(soil=soil, terrain=terrain, initial_speed=5.0,
                                                initial_position=(4.3, 0.0),
                                                shear_memory=memory))
            key = f"{soil}__{memory}"
            rows = []
            for k in range(STEPS):
                u = 2500.0 + 10.0 * k  # N.m
                rows.append(veh.step_values(1e-3, {
                    "sprocket_torque_left": u, "sprocket_torque_right": 0.9 * u,
                    "brake_torque_left": 0.0,
                    "brake_torque_right": 50.0 if k > 100 else 0.0,
                    "drawbar_force": 1000.0}).copy())
            res[f"{key}__outputs"] = np.array(rows)
            for name, a in veh.get_state().arrays.items():
                res[f"{key}__state__{name}"] = np.asarray(a)
            diag = veh.diagnostics()
            res[f"{key}__diag"] = np.array([diag[k] for k in sorted(diag)])
            x = rows[-1][veh.output_names.index("x")]
            print(f"{key}: {time.perf_counter() - t0:.1f} s, x = {x:.4f} m")
    np.savez(out, **res)


if __name__ == "__main__":
    from _identity import main

    main(run, __doc__)
