"""The driver component (speed/steer tables over time or distance) and timed events."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from cosim.components.driver import DriverComponent, Event, Schedule, Table
from cosim.components.iosystem import IOSystemComponent
from cosim.errors import ParameterError, WiringError
from cosim.master import Algorithm, Master, MemoryRecorder


def _vehicle(speed: float = 2.0) -> IOSystemComponent:
    """A point 'vehicle' at constant speed: ẋ = v, outputs x and speed (no feedthrough)."""

    def upd(t, x, u, params):
        return np.array([speed])

    def out(t, x, u, params):
        return np.array([x[0], speed])

    sys = ct.nlsys(upd, out, inputs=["speed_ref"], outputs=["x", "speed"], states=["pos"],
                   name="vehicle")
    return IOSystemComponent(sys, units={"x": "m", "speed": "m/s", "speed_ref": "m/s"},
                             feedthrough={})


def test_table_validation_names_the_table():
    with pytest.raises(ParameterError, match=r"driver.speed.*strictly increase"):
        Table([(0.0, 1.0), (0.0, 2.0)], where="driver.speed")
    with pytest.raises(ParameterError, match="finite"):
        Table([(0.0, float("nan"))])
    with pytest.raises(ParameterError, match=r"steer.*\[-1, 1\]"):
        DriverComponent(Schedule(Table([(0, 1)])), steer=Schedule(Table([(0, 2.0)])))
    assert Table([(0, 0), (10, 5)])(4.0) == 2.0 and Table([(0, 0), (10, 5)])(20.0) == 5.0


def test_table_equals_numpy_interp_bit_for_bit():
    rng = np.random.default_rng(3)
    tables = [[(0.0, 5.0)], [(0.0, 0.0), (0.5, 5.0), (9.0, 5.0)],
              [(-1.0, 1e300), (0.0, -1e300), (1e-9, 3.0)]]
    tables += [np.column_stack([np.cumsum(rng.uniform(1e-3, 2.0, n)) - 3.0,
                                rng.normal(size=n) * 10.0]).tolist() for n in (2, 7, 50)]
    for points in tables:
        table = Table(points)
        xs = np.array([p[0] for p in points])
        probes = np.concatenate([xs, np.nextafter(xs, np.inf), np.nextafter(xs, -np.inf),
                                 rng.uniform(xs[0] - 2.0, xs[-1] + 2.0, 2000),
                                 [np.inf, -np.inf, np.nan]])
        got = np.array([table(float(s)) for s in probes])
        np.testing.assert_array_equal(got, np.interp(probes, table.s, table.y))


def test_speed_reference_over_time():
    drv = DriverComponent(Schedule(Table([(0.0, 0.0), (2.0, 4.0)])))
    assert [p.name for p in drv.inputs] == ["speed"]  # for the distance it reports
    assert all(p.depends_on == () for p in drv.outputs)  # which feeds no output here
    drv.initialise(0.0)
    drv.set_inputs(np.array([3.0]))
    for k in range(10):
        drv.do_step(0.1 * k, 0.1)
    speed_ref, _, distance = drv.get_outputs()
    assert speed_ref == pytest.approx(2.0)
    assert distance == pytest.approx(3.0)  # 3 m/s for 1 s (issue 16: it was always 0)


@pytest.mark.parametrize("source", ["speed", "x"])
def test_speed_reference_over_distance(source):
    # Vehicle at 2 m/s; reference table over distance switches at 3 m, i.e. at t = 1.5 s.
    drv = DriverComponent(Schedule(Table([(0.0, 1.0), (3.0, 1.0), (3.0 + 1e-9, 5.0)]),
                                   over="distance"), distance_from=source)
    rec = MemoryRecorder()
    Master([drv, _vehicle()], algorithm=Algorithm(step=0.05), observers=[rec]).run(3.0)
    d = rec.arrays()
    assert np.allclose(d["distance"], 2.0 * d["time"], atol=1e-12)
    switched = d["time"][d["speed_ref"] > 3.0][0]
    assert switched == pytest.approx(1.55, abs=1e-9)  # first point past 3 m of travel


def test_event_ramps_an_input_and_sets_a_tunable_parameter(make_fmu):
    # ẋ = −k x + u, u ramped 0 -> 2 over [1, 2] s, k stepped 1 -> 3 at t = 2 s; closed form.
    dq = make_fmu("dahlquist", "dq", k=1.0, x0=1.0)
    rec = MemoryRecorder()
    events = [Event(1.0, "dq.u", 2.0, ramp=1.0), Event(2.0, "dq.k", 3.0)]
    h = 0.001
    Master([dq], algorithm=Algorithm(step=h, extrapolation=1), observers=[rec], events=events,
           hold=["dq.u"]).run(3.0)
    t, x = rec.time, rec["x"]

    def exact(tt: float) -> float:
        if tt <= 1.0:
            return math.exp(-tt)
        x1 = math.exp(-1.0)
        if tt <= 2.0:  # ẋ = −x + 2(t−1): x = 2(s−1) + (x1 + 2) e^{−s}, s = t − 1
            s = tt - 1.0
            return 2.0 * (s - 1.0) + (x1 + 2.0) * math.exp(-s)
        x2 = exact(2.0)
        return 2.0 / 3.0 + (x2 - 2.0 / 3.0) * math.exp(-3.0 * (tt - 2.0))

    err = max(abs(xi - exact(ti)) for ti, xi in zip(t, x, strict=True))
    assert err < 1e-5  # midpoint input over each step: O(h²) on the ramp, k exact at 2 s
    assert x[-1] == pytest.approx(2.0 / 3.0 + (exact(2.0) - 2.0 / 3.0) * math.exp(-3.0),
                                  rel=1e-6)


def test_event_on_fixed_parameter_or_output_is_refused(make_fmu):
    dq = make_fmu("dahlquist", "dq")
    with pytest.raises(WiringError, match="not tunable"):
        Master([dq], algorithm=Algorithm(step=0.1), events=[Event(1.0, "dq.x0", 2.0)],
               hold=["dq.u"])
    with pytest.raises(WiringError, match="is an output"):
        Master([dq], algorithm=Algorithm(step=0.1), events=[Event(1.0, "dq.x", 2.0)],
               hold=["dq.u"])
    with pytest.raises(ParameterError, match="ramp"):
        Event(1.0, "dq.u", 1.0, ramp=-1.0)
    with pytest.raises(ParameterError, match=r"component\.port"):
        Event(1.0, "u", 1.0)


def test_the_generic_components_raise_cosims_errors_not_the_vehicles():
    """A bad driver table is a cosim ParameterError (a CosimError the command line reports),
    not the vehicle package's error, whose hierarchy the generic components must not use."""
    import ast
    from pathlib import Path

    from cosim.errors import CosimError
    from fmus.tracked_vehicle.errors import TrackedVehicleError

    with pytest.raises(ParameterError) as err:
        Table([(0.0, 1.0), (0.0, 2.0)], "driver.speed")
    assert isinstance(err.value, CosimError) and not isinstance(err.value, TrackedVehicleError)
    folder = Path(__file__).resolve().parents[2] / "cosim"
    for sub in ("components", "master"):
        for path in (folder / sub).glob("*.py"):
            imported = {node.module for node in ast.walk(ast.parse(path.read_text()))
                        if isinstance(node, ast.ImportFrom) and node.module}
            assert not any(m.startswith("fmus.tracked_vehicle") for m in imported), path
