"""The one-pass evaluation (interpreted and compiled) equals python-control's; loops are refused;
host-step independence; declared system feedthrough."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from pt_vehicle import load

from powertrain import registry
from powertrain.blocks import block
from powertrain.contract import REQUIRED_OUTPUT_NAMES
from powertrain.errors import ContractError
from powertrain.schedule import InterconnectSchedule
from powertrain.stepper import IOSystemStepper
from powertrain.variants import assemble


@pytest.mark.parametrize("name", registry.known_names())
def test_fast_path_equals_python_control(name: str) -> None:
    sys = load(name)
    sched = InterconnectSchedule(sys)
    st = IOSystemStepper(sys)
    rng = np.random.default_rng(3)
    dt = float(sys.dt)
    worst_y = worst_x = 0.0
    for k in range(1500):
        u = np.array([rng.uniform(-2, 20), rng.uniform(-3, 25), rng.uniform(-5, 80),
                      rng.uniform(-5, 80), rng.uniform(-1, 1)])
        x = st.state
        y_ref = np.asarray(sys._out(k * dt, x, u))
        x_ref = np.asarray(sys._rhs(k * dt, x, u))
        w = sched.signals(k * dt, x.tolist(), tuple(u))
        y_c, x_c = sched.compile()(k * dt, x.tolist(), tuple(u.tolist()))
        for y in (sched.outputs(w), y_c):
            worst_y = max(worst_y, np.max(np.abs(np.array(y) - y_ref) / (1 + np.abs(y_ref))))
        for xn in (sched.update(k * dt, x.tolist(), w), x_c):
            worst_x = max(worst_x, np.max(np.abs(np.array(xn) - x_ref) / (1 + np.abs(x_ref))))
        # drive through real operating states (gears, lock-up), not only random jumps
        st.advance(k * dt, dt, [10, 15, 40, 40, 0.1] if k % 500 < 300 else u)
    assert worst_y < 1e-12 and worst_x < 1e-12


def _pass(name: str, ins: tuple[str, ...], outs: tuple[str, ...]) -> ct.NonlinearIOSystem:
    return block(name, ins, outs, lambda t, x, u, p: (u[0],), dt=1e-3,
                 feedthrough={outs[0]: ins})


def test_algebraic_loop_is_refused_when_built() -> None:
    a = _pass("a", ("speed",), ("y",))
    b = _pass("b", ("x",), ("z",))
    c = _pass("c", ("v",), ("w",))
    with pytest.raises(ContractError, match="algebraic loop"):
        assemble("loop", "", [a, b, c], [["b.x", "c.w"], ["c.v", "b.z"]],
                 {n: ["a.y"] for n in REQUIRED_OUTPUT_NAMES})


def test_undriven_block_input_is_named() -> None:
    a = _pass("a", ("throttle",), ("y",))
    with pytest.raises(ContractError, match=r"driven by nothing: \['a.throttle'\]"):
        assemble("open", "", [a], [], {"sprocket_torque_left": ["a.y"]})


@pytest.mark.parametrize("name", ["m113", "electric"])
def test_result_does_not_depend_on_the_host_step(name: str) -> None:
    sys = load(name)
    one, many = IOSystemStepper(sys), IOSystemStepper(sys)
    rng = np.random.default_rng(5)
    for k in range(300):  # 3 s in 10 ms holds
        u = np.array([rng.uniform(0, 15), 12.0, rng.uniform(0, 60), rng.uniform(0, 60), 0.2])
        t = k * 0.01
        one.advance(t, 0.01, u)
        for j in range(10):
            many.advance(round(t * 1000) * 1e-3 + j * 1e-3, 1e-3, u)
    np.testing.assert_array_equal(one.state, many.state)


@pytest.mark.parametrize("name", registry.known_names())
def test_declared_system_feedthrough_covers_every_direct_dependence(name: str) -> None:
    sys = load(name)
    st = IOSystemStepper(sys)
    base = np.array([8.0, 12.0, 30.0, 34.0, 0.3])
    for k in range(2000):  # into gear
        st.advance(k * 1e-3, 1e-3, base)
    y0 = st.outputs(2.0, base)
    for i, inp in enumerate(st.input_names):
        u = base.copy()
        u[i] += 0.7
        changed = {o for o, a, b in zip(st.output_names, y0, st.outputs(2.0, u), strict=True)
                   if a != b}
        undeclared = {o for o in changed if inp not in sys.feedthrough[o]}
        assert not undeclared, f"{inp} changes {undeclared} but is not declared"


@pytest.mark.parametrize("name", registry.known_names())
def test_outputs_then_update_equal_the_one_pass_bit_for_bit(name: str) -> None:
    """The compiled pass in two parts (outputs with what the update reads, then the update)
    gives the one-pass evaluator's outputs and next state exactly; and a stepper asked for
    outputs at two inputs before each step (as a master's refresh asks) follows the same
    states and outputs as one asked once."""
    sys = load(name)
    sched = InterconnectSchedule(sys)
    evaluate = sched.compile()
    asked, plain = IOSystemStepper(sys), IOSystemStepper(sys)
    rng = np.random.default_rng(11)
    dt = float(sys.dt)
    for k in range(1500):
        drive = [10, 15, 40, 40, 0.1] if k % 500 < 300 else [
            rng.uniform(-2, 20), rng.uniform(-3, 25), rng.uniform(-5, 80), rng.uniform(-5, 80),
            rng.uniform(-1, 1)]
        u, other = np.array(drive, dtype=float), np.array(drive, dtype=float) + 0.5
        x = plain.state.tolist()
        y, x_next = evaluate(k * dt, x, tuple(u.tolist()))
        y2, kept = sched.outputs_fn(k * dt, x, tuple(u.tolist()))
        assert y2 == y and sched.update_fn(k * dt, x, kept) == x_next
        asked.outputs(k * dt, other)  # a stale ask, then the inputs the step is taken with
        y_asked = asked.outputs(k * dt, u)
        asked.advance(k * dt, dt, u)
        plain.advance(k * dt, dt, u)
        assert y_asked.tolist() == y
        np.testing.assert_array_equal(asked.state, plain.state)
        np.testing.assert_array_equal(plain.state, x_next)
