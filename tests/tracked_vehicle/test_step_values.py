"""``step_values`` (issue 14: outputs served as one vector to the FMU) equals ``step``.

Two copies of one vehicle, from the same state, are stepped side by side, one through the
dict and one through the vector, over level ground and with the ground memory (the rut
outputs) as well as the per-contact ground (the super-element's constant model ports).
"""

from __future__ import annotations

import numpy as np
import pytest

from fmus.tracked_vehicle.ports import INPUT_NAMES
from fmus.tracked_vehicle.vehicle import VehicleOptions, create_vehicle


@pytest.mark.parametrize(("fidelity", "memory"), [("superelement", "soil"),
                                                  ("superelement", "per_contact"),
                                                  ("detailed", "soil")])
def test_step_values_equals_step(fidelity, memory):
    options = VehicleOptions(fidelity=fidelity, initial_speed=3.0, shear_memory=memory)
    a, b = create_vehicle(options), create_vehicle(options)
    b.set_state(a.get_state())
    inputs = dict.fromkeys(INPUT_NAMES, 0.0)
    for k in range(40):
        inputs.update(sprocket_torque_left=3000.0 + 50.0 * k, sprocket_torque_right=2500.0)
        by_name = a.step(1e-3, inputs)
        vector = b.step_values(1e-3, inputs)
        assert list(by_name) == list(b.output_names)
        np.testing.assert_array_equal(vector, np.array(list(by_name.values())))
        assert b.outputs() == by_name
    assert np.ptp(vector) > 0.0
