"""The compiled pass (numba, from the built-in blocks' twins in ``powertrain.kernels``) gives
the Python pass's outputs and states bit for bit; a power train with a block of the user's
own keeps the Python pass; parameters given to the stepper reach the compiled pass."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pt_vehicle import load

from powertrain import registry
from powertrain.schedule import InterconnectSchedule
from powertrain.stepper import IOSystemStepper


def _drive(k: int, rng: np.random.Generator) -> np.ndarray:
    """Real operating states (gears, lock-up) most of the time, random jumps between."""
    if k % 500 < 300:
        return np.array([10.0, 15.0, 40.0, 40.0, 0.1])
    return np.array([rng.uniform(-2, 20), rng.uniform(-3, 25), rng.uniform(-5, 80),
                     rng.uniform(-5, 80), rng.uniform(-1, 1)])


@pytest.mark.parametrize("name", registry.known_names())
def test_compiled_pass_equals_the_python_pass_bit_for_bit(name: str) -> None:
    sys = load(name)
    sched = InterconnectSchedule(sys)
    python = sched.compile()
    compiled = sched.compile_numba()
    if name == "m113":
        assert compiled is not None  # every block of the default power train has its twin
    if compiled is None:
        pytest.skip(f"{name}: a block without a compiled twin")
    evaluate, outputs, update = compiled
    st = IOSystemStepper(sys)
    rng = np.random.default_rng(7)
    dt = float(sys.dt)
    for k in range(3000):
        u = tuple(_drive(k + 250, rng).tolist())
        x = tuple(st.state.tolist())
        y, x_next = python(k * dt, list(x), u)
        y_c, x_c = evaluate(k * dt, x, u)
        y_o, kept = outputs(k * dt, x, u)
        assert list(y_c) == y and list(y_o) == y
        assert list(x_c) == x_next and list(update(k * dt, x, kept)) == x_next
        st.advance(k * dt, dt, _drive(k, rng))


@pytest.mark.parametrize("params", [None, {"cruise_kp": 2345.0, "cruise_ki": 123.0}])
def test_compiled_stepper_follows_the_python_stepper(params) -> None:
    """The stepper on the compiled pass, asked for outputs twice before each step as a
    master's refresh asks, against the Python pass asked once: the same states and outputs
    bit for bit, with the default and with given parameters."""
    sys = load("m113")
    fast = IOSystemStepper(sys, params=params, compiled=True)
    plain = IOSystemStepper(load("m113"), params=params, compiled=False)
    assert fast.compiled and not plain.compiled
    rng = np.random.default_rng(5)
    for k in range(2000):
        u = _drive(k, rng)
        fast.outputs(k * 1e-3, u + 0.5)
        y = fast.outputs(k * 1e-3, u)
        np.testing.assert_array_equal(y, plain.outputs(k * 1e-3, u))
        fast.advance(k * 1e-3, 1e-3, u)
        plain.advance(k * 1e-3, 1e-3, u)
        np.testing.assert_array_equal(fast.state, plain.state)
    assert np.ptp(fast.state[0]) >= 0.0 and fast.state.tolist() != IOSystemStepper(
        sys).state.tolist()


def test_a_block_of_the_users_own_keeps_the_python_pass() -> None:
    """A block without a compiled twin (as a user's own block is) keeps the whole
    interconnection on the Python pass, with the same outputs."""
    sys = load("m113")
    own = sys.syslist[1]
    own.kernel = None  # the pivot block, as if written by a user: no twin
    assert InterconnectSchedule(sys).compile_numba() is None
    stepper = IOSystemStepper(sys, compiled=True)
    assert not stepper.compiled
    u = np.array([4.0, 5.0, 20.0, 21.0, 0.2])
    np.testing.assert_array_equal(stepper.outputs(0.0, u),
                                  IOSystemStepper(load("m113")).outputs(0.0, u))


def test_the_pass_is_cached_by_its_text_and_compiled_without_a_folder(tmp_path, monkeypatch):
    """The generated module goes to the private cache folder under its hash; a file there
    that is not what its name stands for is written again; a folder that is a symbolic link
    is not used, and without a folder the pass is compiled in memory, with the same results."""
    from powertrain import schedule

    monkeypatch.setenv("TRACKED_COSIM_CACHE", str(tmp_path))
    u, x = (4.0, 5.0, 20.0, 21.0, 0.2), tuple(IOSystemStepper(load("m113")).state.tolist())
    expected = InterconnectSchedule(load("m113")).compile()(0.0, list(x), u)
    first = InterconnectSchedule(load("m113")).compile_numba()
    files = list((tmp_path / "powertrain").glob("pass_*.py"))
    assert len(files) == 1 and (tmp_path / "powertrain").stat().st_mode & 0o077 == 0
    files[0].write_text(files[0].read_text().replace("def outputs", "def outputs_changed"))
    again = InterconnectSchedule(load("m113")).compile_numba()
    assert "def outputs(" in files[0].read_text()
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.setenv("TRACKED_COSIM_CACHE", str(tmp_path / "link"))
    (tmp_path / "link").mkdir()
    (tmp_path / "link" / "powertrain").symlink_to(tmp_path / "elsewhere")
    assert schedule._cache_folder() is None
    memory_schedule = InterconnectSchedule(load("m113"))
    in_memory = memory_schedule.compile_numba()
    for evaluate, _, _ in (first, again, in_memory):
        y, x_next = evaluate(0.0, x, u)
        assert list(y) == expected[0] and list(x_next) == expected[1]
    advance, _ = memory_schedule.compile_numba_arrays()  # the array pass, in memory too
    buffer = np.zeros(memory_schedule.buffer_size)
    buffer[: len(x)] = x
    assert np.isfinite(advance(0, 1, 1e-3, 1e-3, False, buffer, np.array(u)))
    assert buffer[: len(x)].tolist() == list(expected[1])
    assert not list((tmp_path / "elsewhere").iterdir())


@pytest.mark.parametrize("samples", [1, 2])
def test_the_array_pass_follows_the_tuple_pass(samples: int) -> None:
    """``exchange`` (advance, then outputs) and ``outputs_into`` (a master's refresh) over the
    compiled pass's arrays against ``advance`` and ``outputs`` on the tuple pass, as a master
    calls them: the same outputs and states bit for bit over 3000 macro steps of one and of
    two samples, refreshed inputs equal to the step's half the time (the outputs' cache, and
    the next sample computed ahead by the refresh)."""
    sys = load("m113")
    fast = IOSystemStepper(sys, compiled=True)
    tuples = IOSystemStepper(load("m113"), compiled=True)
    assert fast.array_pass
    calls: list[int] = []
    advance, outputs = fast._arrays
    fast._arrays = (lambda *a: calls.append(1) or advance(*a), outputs)
    rng = np.random.default_rng(11)
    tick = samples * float(sys.dt)
    for k in range(3000):
        t = k * tick  # a master's clock, and the step to the next point
        h = (k + 1) * tick - t
        u = _drive(k, rng)
        y = fast.exchange(t, h, u.copy())
        assert y is not None
        tuples.advance(t, h, u.copy())
        assert y.tobytes() == tuples.outputs(t + h, u.copy()).tobytes()
        t = t + h  # as the component keeps its time
        r = u if k % 2 else u + rng.normal(0.0, 0.1, u.size)
        y = fast.outputs_into(t, r.copy())
        assert y is not None and y.tobytes() == tuples.outputs(t, r.copy()).tobytes()
        if k % 250 == 0:
            assert fast.state.tobytes() == tuples.state.tobytes()
    assert fast.state.tobytes() == tuples.state.tobytes()
    # one sample a step: the step after a refresh with its very input is the sample the
    # refresh computed ahead (no second compiled call); never with two samples a step
    assert (0 < len(calls) < 2500) if samples == 1 else len(calls) == 3000


def test_the_array_pass_declines_what_the_tuple_pass_refuses() -> None:
    """A non-finite input, a step off the sample grid or another input type: None, nothing
    changed, and the tuple pass then says what is wrong; a restored state is taken up."""
    from powertrain.errors import StepperError

    stepper = IOSystemStepper(load("m113"), compiled=True)
    u = np.array([4.0, 5.0, 20.0, 21.0, 0.2])
    assert stepper.exchange(0.0, 1e-3, u) is not None
    x = stepper.state
    bad = u.copy()
    bad[1] = np.nan
    assert stepper.exchange(1e-3, 1e-3, bad) is None
    assert stepper.outputs_into(1e-3, bad) is None
    assert stepper.exchange(1e-3, 1.5e-3, u) is None
    assert stepper.exchange(1e-3, 1e-3, u.tolist()) is None
    assert stepper.exchange(1e-3, 1e-3, u.astype(np.float32)) is None
    assert stepper.state.tobytes() == x.tobytes()
    with pytest.raises(StepperError, match="speed_ref"):
        stepper.advance(1e-3, 1e-3, bad)
    with pytest.raises(StepperError, match="multiple"):
        stepper.advance(1e-3, 1.5e-3, u)
    stepper.state = np.zeros_like(x)
    other = IOSystemStepper(load("m113"), compiled=True)
    other.state = np.zeros_like(x)
    y = stepper.exchange(1e-3, 1e-3, u)
    other.advance(1e-3, 1e-3, u)
    assert y.tobytes() == other.outputs(2e-3, u).tobytes()
    assert stepper.state.tobytes() == other.state.tobytes()


def test_the_pass_cache_key_covers_every_module_whose_laws_it_compiles() -> None:
    """The compiled pass is cached by a hash over ``kernels.PASS_SOURCES``: every module of
    the package that ``kernels`` compiles code from must be there, or an edit of its law would
    load a stale pass (numba checks only the file that defines a cached function)."""
    import inspect
    import types

    from powertrain import kernels

    used = {Path(inspect.getfile(v)).name for v in vars(kernels).values()
            if isinstance(v, types.ModuleType) and v.__name__.startswith("powertrain.")}
    compiled_from = {Path(inspect.getfile(getattr(v, "py_func", v))).name
                     for v in vars(kernels).values() if hasattr(v, "py_func")}
    assert used and compiled_from
    assert used | compiled_from <= set(kernels.PASS_SOURCES)
    assert len(compiled_from) >= 9  # the laws are compiled from the block modules themselves
