"""The FMU fast paths (issue 14) give the standard FMU path's results bit for bit.

The in-process path (:data:`cosim.components.fmu.IN_PROCESS`) is off for the first two runs
(the shared library with and without the fast paths) and on for a third. The host side
(:data:`cosim.components.fmu.FAST_ACCESS`: one raw ctypes call on the value
buffer) and the slave side (``fmi_support.guard.FAST_ACCESS``: a get served from the names
found at the first call with the same references) are both switched off for the standard
run. The power-train FMU is one of ours with direct feedthrough, so a get after a set
recomputes its outputs: the path where a stale answer would show.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from cosim.components import fmu as fmu_module
from cosim.components.driver import DriverComponent, Schedule, Table
from cosim.components.fmu import FmuComponent
from cosim.components.iosystem import IOSystemComponent
from cosim.master import Algorithm, Master
from cosim.master.observers import MemoryRecorder


def set_fast_access(on: bool) -> None:
    """Both fast paths on or off, in every copy of ``fmi_support.guard`` loaded (an FMU may
    bring its own)."""
    fmu_module.FAST_ACCESS = on
    for name, module in list(sys.modules.items()):
        if name.endswith("fmi_support.guard"):
            module.FAST_ACCESS = on  # type: ignore[attr-defined]


@pytest.fixture(scope="module")
def powertrain_fmu(tmp_path_factory: pytest.TempPathFactory):
    from cosim.export.powertrain_fmu import build_powertrain_fmu

    return build_powertrain_fmu("m113", tmp_path_factory.mktemp("pt"))


def _run(path, fast: bool, in_process: bool = False) -> tuple[np.ndarray, FmuComponent]:
    from cosim.sprocket import vehicle_sprocket_radius
    from powertrain import contract
    from powertrain.plant import PlantData, point_mass_plant

    set_fast_access(fast)
    fmu_module.IN_PROCESS = in_process
    try:
        driver = DriverComponent(Schedule(Table([(0.0, 0.0), (0.5, 5.0), (9.0, 5.0)])),
                                 steer=Schedule(Table([(0.0, 0.0)])), name="driver")
        radius = vehicle_sprocket_radius("")  # the M113's
        powertrain = FmuComponent(path, name="powertrain",
                                  parameters={"sprocket_radius": radius})
        plant_sys = point_mass_plant(0.01, PlantData.load(sprocket_radius=radius), name="plant")
        units = {n: contract.unit(n) for n in [*plant_sys.input_labels,
                                               *plant_sys.output_labels] if contract.unit(n)}
        units.update({"grade": "1", "position": "m"})
        plant = IOSystemComponent(plant_sys, units=units)
        recorder = MemoryRecorder()
        master = Master([driver, powertrain, plant], algorithm=Algorithm(
            step=0.01, scheme="gauss-seidel"), observers=[recorder], hold=["plant.grade"])
        result = master.run(0.8)
        assert result.ok, result.error
        return np.column_stack(list(recorder.arrays().values())), powertrain
    finally:
        set_fast_access(True)
        fmu_module.IN_PROCESS = True


def test_fast_fmu_paths_equal_the_standard_path_bit_for_bit(powertrain_fmu) -> None:
    fast, component = _run(powertrain_fmu, fast=True)
    standard, _ = _run(powertrain_fmu, fast=False)
    assert component._in_vr._direct is not None  # the fast host path was taken
    assert component._out_vr._direct is not None
    assert np.ptp(fast[:, 0]) > 0 and fast.shape[0] == 81
    assert np.ptp(fast, axis=0).max() > 1.0  # the drive moved: outputs change
    np.testing.assert_array_equal(fast, standard)
    in_process, component = _run(powertrain_fmu, fast=True, in_process=True)
    assert component.in_process and component._in_vr._py is not None
    np.testing.assert_array_equal(in_process, standard)


@pytest.mark.parametrize(("port", "value", "text"), [
    ("steer", 1.5, "is outside [-1.0, 1.0]"), ("steer", -1.0000001, "is outside"),
    ("speed", math.inf, "inputs must be finite"), ("speed_ref", math.nan, "must be finite"),
    ("steer", 1.0, None), ("steer", -1.0, None)])
def test_input_checks_are_the_same_with_the_fast_paths(powertrain_fmu, port, value, text):
    """The slave's one-test set of Real inputs (fast path) refuses and accepts exactly what the
    per-input checks do, with the same message; in process and through the library."""
    from cosim.errors import StepError
    from cosim.sprocket import vehicle_sprocket_radius

    seen = []
    for fast, in_process in ((False, False), (True, False), (True, True)):
        set_fast_access(fast)
        fmu_module.IN_PROCESS = in_process
        component = FmuComponent(powertrain_fmu, name="powertrain",
                                 parameters={"sprocket_radius": vehicle_sprocket_radius("")})
        try:
            component.initialise(0.0)
            u = np.array([float(p.start or 0.0) for p in component.inputs])
            component.set_inputs(u)
            component.do_step(0.0, 0.01)
            u[[p.name for p in component.inputs].index(port)] = value
            try:
                component.set_inputs(u)
                component.do_step(0.01, 0.01)
                seen.append(("ok", component.get_outputs().tolist()))
            except StepError as exc:
                seen.append(("error", str(exc)))
        finally:
            component.terminate()
            set_fast_access(True)
            fmu_module.IN_PROCESS = True
    assert seen[0] == seen[1] == seen[2]
    if text is None:
        assert seen[0][0] == "ok"
    else:
        assert seen[0][0] == "error" and text in seen[0][1], seen[0]
