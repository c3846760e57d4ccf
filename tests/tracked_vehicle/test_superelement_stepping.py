"""The super-element's one compiled step (``superelement/stepping.py``, issue 14) equals, to
the bit, the step it replaced: the five calls from Python (the tile reservation and the pool's
growth, ``kernel.advance``, the overflow flag, ``kernel.output_values``, ``kernel.rut_outputs``).

Two copies of one vehicle, built alike: one steps through ``step_values``, the other is stepped
here by those five calls, as the vehicle's Python did before (main 75f9884).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.tracked_vehicle.conventions import SLIP_SPEED_FLOOR
from fmus.tracked_vehicle.errors import StepError
from fmus.tracked_vehicle.superelement import kernel as K
from fmus.tracked_vehicle.superelement.model import RAY_REACH
from fmus.tracked_vehicle.superelement.reservation import tiles_to_keep_free
from fmus.tracked_vehicle.terrain import ditch
from fmus.tracked_vehicle.terrain.memory_kernel import TILE
from fmus.tracked_vehicle.terrain.rut_outputs import (
    RUT_BAND,
    RUT_GAP,
    RUT_PROFILE_STATIONS,
    RUT_WIDTH_SHARE,
)
from fmus.tracked_vehicle.vehicle import VehicleOptions, create_vehicle


def _five_calls(veh, dt: float, inputs: dict[str, float]) -> np.ndarray:
    """One step of ``veh`` as the model's Python made it before the one call (its private
    fields: the test's reference)."""
    values = veh._hold.update(inputs, veh.time)
    n = max(1, math.ceil(dt / veh.internal_step - 1e-9))
    h = dt / n
    memory = veh.memory
    if memory is not None:
        reach = 0.5 * veh._model.track_width + memory.cell + RAY_REACH
        memory.keep_free(int(tiles_to_keep_free(veh._x, veh._point_boxes(), n * h, reach,
                                                TILE * memory.cell)))
        veh._use_field()
    done = K.advance(veh._x, n, h, values, *veh._packed, tuple(veh._ground.field),
                     veh._ground.memory, 0.0, veh._diag)
    assert done == n
    assert memory is None or not memory.overflowed()
    veh._time += dt
    out = veh._out
    K.output_values(veh._x, veh._diag, veh._model.pitch_radius, veh._hull_offset,
                    veh._track_centre_y, SLIP_SPEED_FLOOR, out, veh._n_arms)
    if memory is not None:
        rear = np.array([np.min(veh._model.hubs[s, :, 0]) for s in range(2)])
        K.rut_outputs(veh._x, tuple(memory.field), rear, veh._track_centre_y,
                      veh.data.track.width, RUT_GAP, RUT_BAND, RUT_WIDTH_SHARE, out,
                      np.array(veh._rut_slots.depth, dtype=np.int64),
                      np.array([sl.start for sl in veh._rut_slots.profile], dtype=np.int64),
                      RUT_PROFILE_STATIONS)
    return out.copy()


@pytest.mark.parametrize(("soil", "memory"), [("lete_sand", "soil"), ("lete_sand", "per_contact"),
                                              ("asphalt", "soil")])
def test_one_compiled_step_equals_the_five_calls_it_replaced(soil, memory):
    """Over a ditch's near wall (rays, a laid link, rut), at 1 ms (one internal step a
    call) and 5 ms (several), the pool full at the start (it grows inside the first step):
    outputs, state and the ground memory's bytes equal at every step."""
    options = VehicleOptions(fidelity="superelement", soil=soil, initial_speed=5.0,
                             shear_memory=memory, initial_position=(0.4, 0.0),
                             terrain=ditch(start=2.5, length=1.0, depth=0.2, ramp=0.0))
    a, b = create_vehicle(options), create_vehicle(options)
    for veh in (a, b):
        if veh.memory is not None:  # one free tile: the reservation must grow the pool
            veh.memory._grow(veh.memory.n_tiles + 1)
    grew = 0
    for k in range(160):
        dt = 1e-3 if k < 120 else 5e-3
        inputs = {"sprocket_torque_left": 3000.0 + 20.0 * k, "sprocket_torque_right": 2800.0,
                  "brake_torque_right": 80.0 if k > 100 else 0.0, "drawbar_force": 500.0}
        tiles = None if a.memory is None else a.memory.field.coords.shape[0]
        one = a.step_values(dt, inputs)
        five = _five_calls(b, dt, inputs)
        np.testing.assert_array_equal(one, five)
        grew += tiles is not None and a.memory.field.coords.shape[0] > tiles
    sa, sb = a.get_state(), b.get_state()
    assert sa.arrays.keys() == sb.arrays.keys()
    for name in sa.arrays:
        np.testing.assert_array_equal(sa.arrays[name], sb.arrays[name])
    assert a.outputs() == b.outputs()
    if a.memory is not None:
        assert grew >= 1  # the pool grew inside a step: the call returned for it and went on
        assert a.memory.to_bytes() == b.memory.to_bytes()
        assert max(one[list(a.output_names).index("rut_depth_left")], 0.0) > 0.0 or \
            soil == "asphalt"


def test_a_diverged_step_names_its_time():
    """A state that turns non-finite stops the step with a StepError at the step's time."""
    veh = create_vehicle(VehicleOptions(fidelity="superelement", initial_speed=2.0,
                                        settle=False))
    veh.step(0.01, {})
    veh.set_chassis_velocity(np.array([np.nan, 0.0, 0.0]), np.zeros(3))
    with pytest.raises(StepError, match="diverged") as err:
        veh.step(0.01, {})
    assert err.value.time == pytest.approx(0.01)
