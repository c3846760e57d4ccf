"""The in-process path for FMUs this project built gives the standard FMU path's results.

:data:`cosim.components.fmu.IN_PROCESS` on: the vehicle FMU's slave is called directly in the
host's interpreter (:mod:`cosim.components.fmu_inprocess`); off: through fmpy, the native shim
and pythonfmu's shared library. The same scenario is run both ways through ``cosim.run.run``
and the results files are compared byte for byte; a failing call gives the same error, and an
FMU not built here keeps the shared library.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim import run as run_module
from cosim.components import fmu as fmu_module
from cosim.components.fmu import FmuComponent
from cosim.errors import StepError
from cosim.scenario import load_scenario

from .conftest_paths import SCENARIOS

_NO_PLOTS = ["plots.enabled=false", "plots.replay=false", "plots.animation=false",
             "plots.fft.enabled=false"]


def _set_fast_access(on: bool, one_call: bool | None = None) -> None:
    import sys

    from cosim.components import iosystem
    from cosim.master import algorithms

    fmu_module.FAST_ACCESS = on
    iosystem.COMPILED_PASS = on  # the power train's compiled pass, or its Python pass
    # one call per component and macro step (exchange), or set_inputs/do_step/get_outputs
    algorithms.ONE_CALL = on if one_call is None else one_call
    for name, module in list(sys.modules.items()):  # the FMU's own copy of the guard too
        if name.endswith("fmi_support.guard"):
            module.FAST_ACCESS = on  # type: ignore[attr-defined]


def _run(scenario_file: str, out: Path, in_process: bool, stop: float,
         fast: bool = True, one_call: bool | None = None) -> FmuComponent:
    made: list[FmuComponent] = []

    def vehicle(scenario, out_dir):
        component = run_module.vehicle_from_fmu(scenario, out_dir)
        made.append(component)
        return component

    scenario = load_scenario(SCENARIOS / scenario_file,
                             overrides=[f"master.stop_time={stop}", *_NO_PLOTS])
    fmu_module.IN_PROCESS = in_process
    _set_fast_access(fast, one_call)
    try:
        summary = run_module.run(scenario, out, progress=False, vehicle_factory=vehicle)
    finally:
        fmu_module.IN_PROCESS = True
        _set_fast_access(True)
    assert summary.completed
    return made[0]


@pytest.mark.parametrize(("scenario_file", "stop"), [("ditch_superelement.toml", 0.3),
                                                      ("ditch_detailed.toml", 0.02)])
def test_in_process_results_file_equals_the_standard_path(tmp_path, scenario_file, stop):
    """In process with every fast path (the slave's vector step and the power train's
    compiled pass among them) against the shared library with none: the same results file,
    byte for byte."""
    fast = _run(scenario_file, tmp_path / "in_process", True, stop)
    standard = _run(scenario_file, tmp_path / "standard", False, stop, fast=False)
    assert fast.in_process and not standard.in_process
    a = (tmp_path / "in_process" / "results.csv").read_bytes()
    b = (tmp_path / "standard" / "results.csv").read_bytes()
    assert a.count(b"\n") == round(stop / 1e-3) + 2  # header + t0 + every macro step
    data = np.loadtxt(tmp_path / "standard" / "results.csv", delimiter=",", skiprows=1)
    assert np.ptp(data, axis=0).max() > 0.1  # the vehicle moved: the values change
    assert a == b
    for name in ("results.units.json",):
        assert (tmp_path / "in_process" / name).read_bytes() == (
            tmp_path / "standard" / name).read_bytes()


def test_one_call_per_step_results_file_equals_three_calls(tmp_path):
    """Every fast path on, the master calling each component once a macro step
    (``Component.exchange``: the vehicle slave's step in one call in process, the power
    train's compiled pass over arrays) against the same with set_inputs, do_step and
    get_outputs: the same results file, byte for byte."""
    _run("ditch_superelement.toml", tmp_path / "one", True, 0.3)
    _run("ditch_superelement.toml", tmp_path / "three", True, 0.3, one_call=False)
    a = (tmp_path / "one" / "results.csv").read_bytes()
    assert a.count(b"\n") == 302 and a == (tmp_path / "three" / "results.csv").read_bytes()


@pytest.fixture(scope="module")
def powertrain_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from cosim.export.powertrain_fmu import build_powertrain_fmu

    return build_powertrain_fmu("m113", tmp_path_factory.mktemp("pt"))


def _failing_step(path: Path, in_process: bool, one_call: bool = False) -> tuple[str, list]:
    from cosim.sprocket import vehicle_sprocket_radius

    fmu_module.IN_PROCESS = in_process
    component = FmuComponent(path, name="powertrain",
                             parameters={"sprocket_radius": vehicle_sprocket_radius("")})
    try:
        component.initialise(0.0)
        assert component.in_process is in_process
        u = np.array([float(p.start or 0.0) for p in component.inputs])
        if one_call:  # the three calls in one, in process the slave's own
            assert (component._one_call is not None) is in_process
            y = component.exchange(0.0, 0.01, u.copy())
        else:
            component.set_inputs(u)
            component.do_step(0.0, 0.01)
            y = component.get_outputs()
        assert np.all(np.isfinite(y))
        u[0] = math.inf  # refused by the slave's input check: an error logged, fmi2Error
        with pytest.raises(StepError) as info:
            if one_call:
                component.exchange(0.01, 0.01, u)
            else:
                component.set_inputs(u)
        return str(info.value), [m for m in component.messages if m[0] != "ok"]
    finally:
        component.terminate()
        fmu_module.IN_PROCESS = True


def test_in_process_errors_equal_the_standard_path(powertrain_fmu) -> None:
    fast = _failing_step(powertrain_fmu, True)
    standard = _failing_step(powertrain_fmu, False)
    assert "inputs must be finite" in fast[0]
    assert fast == standard
    # the step's calls made as one (FmuComponent.exchange), in process and through the library
    assert _failing_step(powertrain_fmu, True, one_call=True) == standard
    assert _failing_step(powertrain_fmu, False, one_call=True) == standard


def test_fmus_not_built_here_keep_the_shared_library(c_fmus, tmp_path) -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "master" / "fmus"))
    try:
        from build import build_test_fmu  # a plain pythonfmu FMU: no build stamp of ours
    finally:
        sys.path.pop(0)
    for path in (next(iter(c_fmus.values())), build_test_fmu("dahlquist", tmp_path)):
        component = FmuComponent(path)
        try:
            component.initialise(0.0)
            assert not component.in_process, path
            component.do_step(0.0, 0.01)
        finally:
            component.terminate()


def test_outputs_served_as_the_model_vector_equal_the_values_read(tmp_path) -> None:
    """In process, all outputs are read as the model's output vector (``_output_array``,
    issue 14): bit for bit what ``get_real`` gives, after every step; a copy (the caller may
    write to it); dropped after a restored state until the next step, and not used with the
    fast paths off."""
    scenario = load_scenario(SCENARIOS / "ditch_superelement.toml",
                             overrides=["master.stop_time=0.01", *_NO_PLOTS])
    (tmp_path / run_module.TERRAIN_FILE).write_text(run_module.terrain_file_text(scenario))
    component = run_module.vehicle_from_fmu(scenario, tmp_path)
    try:
        component.initialise(0.0)
        assert component.in_process
        slave = component._fmu.slave
        vrs = component._out_vr._py[1]
        u = np.array([4000.0, 3500.0, 0.0, 0.0, 0.0])

        def listed() -> bytes:
            return np.array(slave.get_real(vrs), dtype=float).tobytes()

        assert slave._output_array(vrs) is None  # no step yet: the values as stored
        assert component.get_outputs().tobytes() == listed()
        for k in range(4):
            component.set_inputs(u)
            component.do_step(k * 1e-3, 1e-3)
            assert slave._output_array(vrs) is not None
            served = component.get_outputs()
            assert served.tobytes() == listed()
            served[:] = 0.0
            assert component.get_outputs().tobytes() == listed()
        assert np.ptp(component.get_outputs()) > 0.0
        component.do_step(4e-3, 1e-3)  # the outputs not read since: the FMU state has them
        served = component.get_outputs()
        state = component.save_state()
        saved = state[1].adapter["values"]
        assert np.array([saved[p.name] for p in component.outputs]).tobytes() == served.tobytes()
        component.do_step(5e-3, 1e-3)
        component.restore_state(state)
        assert slave._output_array(vrs) is None
        assert component.get_outputs().tobytes() == served.tobytes() == listed()
        state = component.save_state()
        component.do_step(5e-3, 1e-3)
        component.restore_state(state)
        assert slave._output_array(vrs) is None
        assert component.get_outputs().tobytes() == listed()
        component.do_step(5e-3, 1e-3)
        assert slave._output_array(vrs) is not None
        assert slave._output_array(vrs[:-1]) is None  # not all the outputs: the list
        _set_fast_access(False)
        try:
            assert slave._output_array(vrs) is None
            assert component.get_outputs().tobytes() == listed()
        finally:
            _set_fast_access(True)
    finally:
        component.terminate()


@pytest.mark.parametrize("failure", ["raises", "nan"])
def test_a_failing_step_in_one_call_fails_as_the_three_calls(tmp_path, failure) -> None:
    """The vehicle slave's step made with its set in one call (``Fmi2Adapter._exchange``):
    a model that raises, or one whose outputs are not finite, gives the error of
    set_inputs + do_step, with the same messages."""
    scenario = load_scenario(SCENARIOS / "ditch_superelement.toml",
                             overrides=["master.stop_time=0.01", *_NO_PLOTS])
    found = []
    for one_call in (True, False):
        out = tmp_path / str(one_call)
        out.mkdir()
        (out / run_module.TERRAIN_FILE).write_text(run_module.terrain_file_text(scenario))
        component = run_module.vehicle_from_fmu(scenario, out)
        try:
            component.initialise(0.0)
            assert component.in_process and component._one_call is not None
            u = np.array([4000.0, 3500.0, 0.0, 0.0, 0.0])
            component.exchange(0.0, 1e-3, u.copy())
            model = component._fmu.slave._vehicle
            good = model.step_values

            def broken(dt, inputs, good=good):
                if failure == "raises":
                    raise ValueError("the wall came too soon")
                y = good(dt, inputs)
                y[3] = math.nan
                return y

            model.step_values = broken
            with pytest.raises(StepError) as info:
                if one_call:
                    component.exchange(1e-3, 1e-3, u.copy())
                else:
                    component.set_inputs(u.copy())
                    component.do_step(1e-3, 1e-3)
            found.append((str(info.value), [m for m in component.messages if m[0] != "ok"]))
        finally:
            component.terminate()
    assert found[0] == found[1]
    assert ("the wall came too soon" if failure == "raises" else "is nan") in found[0][0]
