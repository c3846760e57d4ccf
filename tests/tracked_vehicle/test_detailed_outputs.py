"""The detailed vehicle's compiled outputs (``detailed/outputs.fill_outputs``) against the
numpy expressions they replaced (issue 14), on a vehicle in motion with the soil in contact.

The reference below is the former ``compute_outputs`` body, kept here as the definition of
each output: the compiled pass must give the same values to rounding (sums reordered).
"""

from __future__ import annotations

import numpy as np
import pytest

from fmus.tracked_vehicle.conventions import SLIP_SPEED_FLOOR, rotation_matrix, tait_bryan
from fmus.tracked_vehicle.vehicle import VehicleOptions, create_vehicle

RTOL = 1e-12
"""Agreement asked for, relative to max(|value|, 1) (rounding of reordered sums)."""


def _reference(veh, vz0, dt, start) -> dict[str, float]:
    """The outputs by the former numpy code (mean-over-step variant after a step)."""
    b, index, geo = veh.bodies, veh.index, veh.out_geo
    c = index.chassis
    ac = rotation_matrix(b.q[c])
    rot = veh.work.rot
    roll, pitch, yaw = tait_bryan(ac)
    heading = np.array([ac[0, 0], ac[1, 0], 0.0])
    heading /= np.linalg.norm(heading)
    out = {"speed": float(b.v[c] @ heading), "x": b.r[c, 0], "y": b.r[c, 1], "z": b.r[c, 2],
           "roll": roll, "pitch": pitch, "yaw": yaw, "yaw_rate": float((ac @ b.w[c])[2]),
           "vertical_acceleration": float((b.v[c, 2] - vz0) / dt),
           "vehicle_mass": geo.total_mass}
    r0, yaw0 = start
    v_mean = (b.r[c] - r0) / dt
    yaw_rate_mean = float(np.angle(np.exp(1j * (yaw - yaw0)))) / dt
    n_left = index.links[0].stop - index.links[0].start
    pins = veh.element_map.pins
    for side, name in enumerate(("left", "right")):
        spin = float(veh.work.spin_acc[side])
        v_side = float(v_mean @ heading) - yaw_rate_mean * float(geo.track_y[side])
        out[f"sprocket_speed_{name}"] = spin
        v_track = spin * geo.chain_radius
        out[f"slip_{name}"] = (v_track - v_side) / max(abs(v_track), SLIP_SPEED_FLOOR)
        sl = index.links[side]
        rel = (b.r[sl] - b.r[c]) @ rot[c]
        zdown = rot[sl][:, :, 2] @ rot[c][:, 2]
        lo, hi = sorted((geo.idler_x, geo.sprocket_x))
        free = (zdown < -0.9) & (rel[:, 0] > lo) & (rel[:, 0] < hi)
        both = free & np.roll(free, -1)
        rows = pins[side][both] if both.any() else pins[side]
        a_rows = sl.start + (rows - pins[side][0])
        out[f"track_tension_{name}"] = float(np.mean(np.einsum(
            "ij,ij->i", veh.work.bu_acc[rows], rot[a_rows][:, :, 1])))
        part = slice(0, n_left) if side == 0 else slice(n_left, None)
        touching = veh.ground.acc_pressure[part] > 0.0
        count = touching.sum(axis=1)
        per_link = (veh.ground.sinkage[part] * touching).sum(axis=1)[count > 0] / count[
            count > 0]
        out[f"sinkage_{name}"] = float(per_link.mean()) if per_link.size else 0.0
        f = veh.work.wh_acc[veh.element_map.road_wheels[side]]
        for k, load in enumerate(np.sqrt((f * f).sum(axis=1))):
            out[f"road_wheel_load_{name}_{k + 1}"] = float(load)
    return out


@pytest.fixture(scope="module")
def rolling():
    """A detailed M113 on LETE sand at 5 m/s, driven for 0.1 s in 1 ms steps."""
    veh = create_vehicle(VehicleOptions(soil="lete_sand", initial_speed=5.0))
    for _ in range(100):
        veh.step(1e-3, {"sprocket_torque_left": 3000.0, "sprocket_torque_right": 2000.0})
    return veh


def test_compiled_outputs_equal_the_numpy_definitions(rolling):
    veh = rolling
    c = veh.index.chassis
    vz0 = float(veh.bodies.v[c, 2])
    start = (veh.bodies.r[c].copy(), tait_bryan(rotation_matrix(veh.bodies.q[c]))[2])
    out = veh.step(1e-3, {"sprocket_torque_left": 3000.0, "sprocket_torque_right": 2000.0})
    expected = _reference(veh, vz0, 1e-3, start)
    assert out["sinkage_left"] > 0.0 and out["track_tension_left"] != 0.0  # in contact
    for name, value in expected.items():
        assert out[name] == pytest.approx(value, rel=RTOL, abs=RTOL), name


def test_a_changed_output_would_be_caught(rolling):
    """The comparison can fail: a tension on the wrong axis differs far beyond RTOL."""
    veh = rolling
    pins = veh.element_map.pins[0]
    sl = veh.index.links[0]
    wrong = float(np.mean(np.einsum("ij,ij->i", veh.work.bu_acc[pins],
                                    veh.work.rot[sl][:, :, 0])))
    assert veh.outputs()["track_tension_left"] != pytest.approx(wrong, rel=1e-3)


def test_outputs_at_creation_are_finite_and_at_rest():
    veh = create_vehicle(VehicleOptions(soil="lete_sand"))
    out = veh.outputs()
    assert all(np.isfinite(list(out.values())))
    assert abs(out["speed"]) < 1e-2 and abs(out["sprocket_speed_left"]) < 1e-1
    assert out["vertical_acceleration"] == 0.0


def test_output_kernels_recompile_when_the_code_they_call_changes():
    """``step_outputs`` calls borrowed views and the rigid-body helpers from other files;
    numba's own cache checks only ``outputs.py``, so its stamp must cover those files too."""
    from fmus.tracked_vehicle import detailed
    from fmus.tracked_vehicle.detailed.outputs import step_outputs
    from fmus.tracked_vehicle.soil import _numba_cache

    locator = step_outputs._cache._impl.locator
    assert type(locator).__name__ == "PackageStampedLocator"
    assert set(detailed.DETAILED_SOURCES) <= set(locator._stamped_sources)
    assert {"rigid.py", "borrow.py"} <= set(locator._stamped_sources)
    assert set(_numba_cache.KERNEL_SOURCES) <= set(locator._stamped_sources)
