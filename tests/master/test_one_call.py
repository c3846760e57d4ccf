"""The master's fixed-step pass with one call per component and step (``exchange``, and
``outputs_for`` in the refresh; :data:`cosim.master.algorithms.ONE_CALL`) gives the results of
the three calls (set_inputs, do_step, get_outputs) bit for bit: a driver, the compiled ``m113``
power train, a vehicle stand-in and an FMU through its shared library, with inputs ramped
and a parameter set by events, Gauss-Seidel and Jacobi."""

from __future__ import annotations

import numpy as np
import pytest

from cosim import run as run_module
from cosim.components.base import Causality, Component, PortSpec
from cosim.components.driver import DriverComponent, Event, Schedule, Table
from cosim.master import Algorithm, Master, MemoryRecorder, algorithms


class _Vehicle(Component):
    """Speed and sprocket speeds from the torques (a first-order lag), and ``x``."""

    def __init__(self) -> None:
        super().__init__("vehicle")
        ins = ["sprocket_torque_left", "sprocket_torque_right", "brake_torque_left",
               "brake_torque_right"]
        self._set_ports([PortSpec(n, Causality.INPUT, "N.m", start=0.0) for n in ins] + [
            PortSpec(n, Causality.OUTPUT, unit) for n, unit in (
                ("speed", "m/s"), ("sprocket_speed_left", "rad/s"),
                ("sprocket_speed_right", "rad/s"), ("x", "m"))])
        self.calls = 0

    def initialise(self, t0: float) -> None:
        self.v, self.x, self.u = 4.0, 0.0, np.zeros(4)

    def set_inputs(self, values: np.ndarray) -> None:
        self.u = np.array(values)

    def do_step(self, t: float, h: float) -> None:
        self.calls += 1
        drive = self.u[0] + self.u[1] - self.u[2] - self.u[3]
        self.v += h * (drive / 4.0e4 - 0.05 * self.v)
        self.x += h * self.v

    def get_outputs(self) -> np.ndarray:
        w = self.v / 0.25
        return np.array([self.v, w, w * 1.001, self.x])


def _run(dahlquist, scheme: str, one_call: bool) -> tuple[dict, object, int]:
    algorithms.ONE_CALL = one_call
    try:
        driver = DriverComponent(Schedule(Table([(0.0, 4.0), (0.2, 6.0), (0.5, 5.0)])),
                                 Schedule(Table([(0.0, 0.0), (1.0, 0.3)]), over="distance"),
                                 distance_from="x")
        powertrain = run_module.powertrain_model("m113", {}, "powertrain", "powertrain",
                                                 sprocket_radius=0.2426)
        vehicle = _Vehicle()
        dq = dahlquist()
        rec = MemoryRecorder()
        events = [Event(0.1, "powertrain.steer", -0.2, ramp=0.2),
                  Event(0.3, "dq.k", 3.0), Event(0.15, "dq.u", 2.0, ramp=0.1)]
        result = Master([driver, powertrain, vehicle, dq],
                        connections={"driver.x": "vehicle.x"},
                        algorithm=Algorithm(step=1e-3, scheme=scheme), observers=[rec],
                        events=events, hold=["dq.u"]).run(0.6)
        assert powertrain.stepper.array_pass
        return rec.arrays(), result, vehicle.calls
    finally:
        algorithms.ONE_CALL = True


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_one_call_per_component_gives_the_three_calls_results(make_fmu, scheme):
    def dahlquist():
        return make_fmu("dahlquist", "dq", k=1.0, x0=1.0)

    one, r1, n1 = _run(dahlquist, scheme, True)
    three, r3, n3 = _run(dahlquist, scheme, False)
    assert r1.ok and r3.ok and n1 == n3 == 600
    assert list(one) == list(three)
    for name in one:
        assert one[name].tobytes() == three[name].tobytes(), name
    assert np.ptp(one["powertrain.sprocket_torque_left"]) > 0  # the power train acts
    assert np.ptp(one["powertrain.gear"]) >= 0 and np.ptp(one["dq.x"]) > 0
    for key in ("macro_steps", "iterations", "t_end", "min_step", "max_step", "rollbacks"):
        assert getattr(r1, key) == getattr(r3, key), key
