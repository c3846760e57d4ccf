"""The super-element kernel in stages: results kept, ports wired by name.

The kernel was split from one 542-line ``tree_step`` into stages; the split changed no
arithmetic, so every case of ``superelement_cases.py`` must reproduce the outputs recorded
before it (``tests/data/superelement_reference.npz``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from superelement_cases import CASES, REFERENCE, run_case

from fmus.tracked_vehicle.ports import INPUT_NAMES, OUTPUT_NAMES
from fmus.tracked_vehicle.superelement import kernel as K

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def reference():
    return np.load(REFERENCE)


@pytest.mark.parametrize("case", list(CASES))
def test_runs_match_the_recording_before_the_split(case, reference):
    """Every output at every step and the final state, to rtol 1e-9 of each signal's scale:
    the stages do the same floating-point operations in the same order, so the results are
    expected bit for bit; the tolerance only allows a compiler's different rounding (a 1 ulp
    change grows to ~1e-12 relative over the 80 steps of a contact-rich run)."""
    assert tuple(reference["output_names"]) == OUTPUT_NAMES
    res = run_case(case)
    for key in ("outputs", "x", "diagnostics"):
        ref = reference[f"{case}/{key}"]
        got = res[key]
        assert got.shape == ref.shape
        scale = np.max(np.abs(ref), axis=0) if ref.ndim == 2 else np.abs(ref).max()
        err = np.abs(got - ref)
        bound = 1e-9 * (np.abs(ref) + scale)
        worst = np.unravel_index(np.argmax(err - bound), err.shape)
        assert np.all(err <= bound), (f"{case}: {key}{list(worst)} = {got[worst]!r}, recorded "
                                      f"{ref[worst]!r}")


def test_a_renamed_or_new_port_fails_at_import():
    """The slots come from ports.py by name: a port the kernel reads that is not declared
    there, or a declared port the kernel does not wire, is an import error, not a value read
    from the neighbouring slot."""
    with pytest.raises(LookupError, match="drawbar_force"):
        K.port_slot(tuple(n if n != "drawbar_force" else "drawbar" for n in INPUT_NAMES),
                    "drawbar_force")
    code = ("import fmus.tracked_vehicle.ports as p\n"
            "p.OUTPUT_NAMES = tuple('forward_speed' if n == 'speed' else n "
            "for n in p.OUTPUT_NAMES)\n"
            "import fmus.tracked_vehicle.superelement.kernel\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, env=dict(os.environ, NUMBA_DISABLE_JIT="1"))
    assert res.returncode != 0
    assert "reads port 'speed', which ports.py does not declare" in res.stderr
    code = ("import fmus.tracked_vehicle.ports as p\n"
            "p.OUTPUT_NAMES = p.OUTPUT_NAMES + ('belt_temperature',)\n"
            "import fmus.tracked_vehicle.superelement.kernel\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, env=dict(os.environ, NUMBA_DISABLE_JIT="1"))
    assert res.returncode != 0
    assert "does not wire: belt_temperature" in res.stderr


_REORDERED = """
import json, sys
import numpy as np
import fmus.tracked_vehicle.ports as p
if sys.argv[1] == "reversed":
    p.INPUTS, p.OUTPUTS = p.INPUTS[::-1], p.OUTPUTS[::-1]
    p.INPUT_NAMES = tuple(q.name for q in p.INPUTS)
    p.OUTPUT_NAMES = tuple(q.name for q in p.OUTPUTS)
from fmus.tracked_vehicle.superelement import kernel as K
# one state, by name: drive, brake and drawbar inputs; outputs of a tilted, moving hull
x = np.zeros(K.state_size(0))
x[K.X_Q:K.X_Q + 4] = np.array([1.0, 0.05, -0.08, 0.3]) / np.linalg.norm([1.0, 0.05, -0.08, 0.3])
x[K.X_R:K.X_R + 3] = (1.0, 2.0, 0.5)
x[K.X_V:K.X_V + 3] = (3.0, 0.2, -0.1)
x[K.X_W:K.X_W + 3] = (0.1, -0.2, 0.3)
x[K.X_PSID:K.X_PSID + 2] = (11.0, 13.0)
x[K.X_ACC:K.X_ACC + 6] = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
D = np.arange(K.N_D, dtype=float) + 1.0
out = np.zeros(len(p.OUTPUT_NAMES))
K.output_values(x, D, 0.25, np.array([0.1, 0.0, 0.2]), np.array([1.3, -1.3]), 0.1, out)
by_name = {"sprocket_torque_left": 100.0, "sprocket_torque_right": 200.0,
           "brake_torque_left": 300.0, "brake_torque_right": 400.0, "drawbar_force": 500.0}
inputs = np.array([by_name[n] for n in p.INPUT_NAMES])
drive = [inputs[K.IN_TORQUE[0]], inputs[K.IN_TORQUE[1]], inputs[K.IN_BRAKE[0]],
         inputs[K.IN_BRAKE[1]], inputs[K.IN_DRAWBAR]]
print(json.dumps({"outputs": dict(zip(p.OUTPUT_NAMES, out.tolist())), "inputs": drive}))
"""


def test_reordered_ports_keep_every_value_on_its_name():
    """With the port table reversed, the kernel's outputs land on the same names and it
    reads the same inputs by name (pure-Python run of the kernel functions)."""
    res = {}
    for order in ("declared", "reversed"):
        run = subprocess.run([sys.executable, "-c", _REORDERED, order], capture_output=True,
                             text=True, cwd=ROOT, env=dict(os.environ, NUMBA_DISABLE_JIT="1"),
                             check=True)
        res[order] = json.loads(run.stdout)
    assert res["declared"]["inputs"] == [100.0, 200.0, 300.0, 400.0, 500.0]
    assert res["reversed"]["inputs"] == res["declared"]["inputs"]
    declared, rev = res["declared"]["outputs"], res["reversed"]["outputs"]
    assert set(declared) == set(OUTPUT_NAMES)
    for name in OUTPUT_NAMES:
        assert rev[name] == declared[name], name
    assert declared["road_wheel_load_right_1"] == 1.0 + K.D_WHEEL_LOAD + 5
    assert declared["track_tension_right"] == 1.0 + K.D_TENSION + 1


def _same(got, want, name):
    if isinstance(want, np.ndarray):
        assert got.shape == want.shape, name
        assert np.array_equal(got, want.astype(got.dtype)), name
        assert got.dtype == (np.int64 if want.dtype.kind in "biu" else np.float64), name
    else:
        assert got == want, name


@pytest.mark.parametrize("terrain", ["flat", "ditch"])
def test_packed_arrays_unpack_to_the_named_model_and_ground(terrain):
    """The kernel reads parameters and terrain from two flat arrays (kernel.pack_kernel);
    unpacked in compiled code they are the TreeModel's and the Ground's fields, value for
    value and shape for shape (a TreeModel field added without its place in unpack_model
    fails here, in pack_model's shape check, or at compile)."""
    from fmus.tracked_vehicle.superelement import create_superelement
    from fmus.tracked_vehicle.terrain import ditch
    from fmus.tracked_vehicle.vehicle import VehicleOptions

    options = VehicleOptions(fidelity="superelement", settle=False, terrain=None if terrain
                             == "flat" else ditch(start=2.5, length=5.0, depth=0.2, ramp=0.05))
    veh = create_superelement(options)
    model, ground = veh._model, veh._ground
    back_model = K.unpacked_model(*K.pack_model(model))
    back_kernel, back_ground = K.unpacked_kernel(*K.pack_kernel(model, ground),
                                                 tuple(ground.field), ground.memory)
    for back in (back_model, back_kernel):
        assert back._fields == model._fields
        for name in model._fields:
            _same(getattr(back, name), getattr(model, name), name)
    for name in ("kind", "params", "grid", "grid_meta", "patches", "soil_table", "memory",
                 "top"):
        _same(getattr(back_ground, name), getattr(ground, name), name)
    with pytest.raises(ValueError, match=r"TreeModel\.arm_pivot"):
        K.pack_model(model._replace(arm_pivot=model.arm_pivot[:-1]))


def test_interp_is_numpys():
    """The suspension's damper table lookup reproduces np.interp bit for bit: inside, at and
    beyond the samples, and for NaN."""
    xp = np.array([-1.0, -0.25, 0.0, 0.25, 1.0])
    fp = np.array([-3000.0, -1500.0, 0.0, 3500.0, 6500.0])
    xs = np.concatenate([np.linspace(-1.5, 1.5, 301), xp, [np.nan, -np.inf, np.inf]])
    got = np.array([K._interp(x, xp, fp) for x in xs])
    np.testing.assert_array_equal(got, np.interp(xs, xp, fp))
