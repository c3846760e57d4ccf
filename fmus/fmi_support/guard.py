"""The checked core of every slave we build, the same for FMI 2.0 and FMI 3.0.

A model slave subclasses :class:`GuardedSlave`, declares its variables in ``INPUTS``,
``OUTPUTS`` and ``PARAMETERS`` and implements :meth:`GuardedSlave._start`,
:meth:`GuardedSlave._step`, :meth:`GuardedSlave._save_model` and
:meth:`GuardedSlave._load_model`. It names no FMI version: the FMU's entry module combines it
with an adapter, :class:`.fmi2.Fmi2Adapter` (pythonfmu 0.7) or :class:`.fmi3.Fmi3Adapter`
(pythonfmu3), which registers the variables, writes the model description and maps the
version's calls onto the checked ones here. So the ports, units, parameters, checks and FMU
state are one source for both versions.

pythonfmu and pythonfmu3 turn any Python exception into ``fatal`` and drop the Python object
of the instance, so every entry point here catches, logs a message with status *error* and
leaves the instance in an error state instead. The native shims (``native/shim.c`` and
``native/shim3.c``) in front of the pythonfmu binaries turn "an error was logged during this
call" into the status *error* and forward error and warning messages to the host.
"""

from __future__ import annotations

import math
import operator
import sys
from collections.abc import Mapping, Sequence
from enum import StrEnum
from operator import itemgetter
from pathlib import Path
from typing import Any, ClassVar, NamedTuple

import numpy as np

from .resources import resource_path
from .signals import Parameter, Signal
from .snapshot import Snapshot, SnapshotError

_PY_TYPES = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


def _tuple_getter(names: Sequence[str]) -> Any:
    """``mapping -> tuple of mapping[name]`` for ``names``, as one C call (itemgetter)."""
    if len(names) == 1:
        name = names[0]
        return lambda values: (values[name],)
    return itemgetter(*names)


def _list_getter(names: Sequence[str]) -> Any:
    """``mapping -> [mapping[name] for name in names]`` as one C call."""
    get = _tuple_getter(names)
    return lambda values: list(get(values))

_NO_PLAN = object()

#: Serve a get with the value references of an earlier get (the host's per-step reads) from
#: the names found then, instead of looking every reference up again, and a set of Real inputs
#: with one finiteness and bounds test (issue 14). Off: every call resolves and checks each
#: reference (the benchmark compares both; the values are the same).
FAST_ACCESS = True


class Declared(NamedTuple):
    """What one value reference stands for: element names (one for a scalar), kind, type."""

    names: tuple[str, ...]
    kind: str  # "parameter", "input" or "output"
    type: str  # "Real", "Integer", "Boolean" or "String"


class SlaveError(Exception):
    """A problem to report to the host as an error; the message says what and where."""


class Phase(StrEnum):
    """Where the instance is in the co-simulation state machine (FMI 2.0 and 3.0 alike)."""

    INSTANTIATED = "instantiated"
    INITIALISATION = "initialisation"
    STEPPING = "stepping"
    ERROR = "error"
    TERMINATED = "terminated"


def _relative_time_tolerance(t: float) -> float:
    # hosts accumulate communication points in floating point; 1e-9 relative covers 1e6
    # accumulated steps and still refuses any step that is off by a real amount
    return 1e-9 * max(1.0, abs(t))


class GuardedSlave:
    """Base of our model slaves: declared ports, checked calls, complete state.

    Class attributes a subclass sets
    --------------------------------
    INPUTS, OUTPUTS : tuple of Signal
        Real inputs and outputs.
    PARAMETERS : tuple of Parameter
        Fixed parameters (set before initialisation, checked when it ends).
    FEEDTHROUGH : mapping of str to sequence of str
        Output -> inputs it depends on within a communication point. Outputs not listed
        have no direct feedthrough. When non-empty, :meth:`_outputs_now` is called to
        refresh outputs after inputs change.
    DEFAULT_EXPERIMENT : (float, float, float)
        Start time, stop time and step size [s] for the model description.
    DESCRIPTION : str
        Model description text.
    """

    INPUTS: ClassVar[tuple[Signal, ...]] = ()
    OUTPUTS: ClassVar[tuple[Signal, ...]] = ()
    PARAMETERS: ClassVar[tuple[Parameter, ...]] = ()
    FEEDTHROUGH: ClassVar[Mapping[str, Sequence[str]]] = {}
    DEFAULT_EXPERIMENT: ClassVar[tuple[float, float, float]] = (0.0, 10.0, 0.01)
    DESCRIPTION: ClassVar[str] = ""

    # The adapter (after this class in the method order, so not defined here) provides
    # FMI ("fmi2" or "fmi3", for call names in messages), _ERROR_STATUS (the version's error
    # status) and _register_variables.
    FMI: ClassVar[str]
    _ERROR_STATUS: ClassVar[Any]
    _WARNING_STATUS: ClassVar[Any]

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)  # the adapter's pythonfmu base
        self.modelName = type(self).__name__
        self.description = self.DESCRIPTION
        self.resource_dir: Path | None = resource_path(kwargs.get("resources"))
        _dedupe_sys_path()

        self._phase = Phase.INSTANTIATED
        self._time = 0.0
        self._error = ""
        self._started_with: dict[str, Any] | None = None  # parameters the model was built with
        self._inputs_dirty = False
        self._vector_step = False  # the model's step gives its outputs as one vector
        # that vector as the last step gave it (float64, in output order, all finite), while
        # the outputs are its values; None when they came any other way. Pending: not yet
        # written into the value dict (that is done when a value is first read)
        self._output_vector: Any = None
        self._outputs_pending = False
        self._vector_vrs: list[int] | None = None  # value references read as the vector
        # (input and output value references of _exchange_ready, its names and bounds)
        self._exchange_plan: tuple[Any, Any, Any] | None = None
        self._end_requested = ""  # why the model asks the host to end the simulation
        self._values: dict[str, Any] = {}
        self._by_vr: dict[int, Declared] = {}
        # (type, *value references) -> (element names, reads an output), or None where the
        # general path must answer (an unknown or mistyped reference, the independent one)
        self._get_plans: dict[tuple[Any, ...], tuple[tuple[str, ...], bool, Any] | None] = {}
        # value references of a Real set -> (names, lower bounds, upper bounds) of inputs
        # only, or None where the general path must answer
        self._set_plans: dict[tuple[int, ...], Any] = {}
        self._output_names = tuple(s.name for s in self.OUTPUTS)
        self._vector_shape = (len(self._output_names),)
        self._output_getter = _tuple_getter(self._output_names)
        self._inputs = {s.name: s for s in self.INPUTS}
        self._params = {p.name: p for p in self.PARAMETERS}
        for p in self.PARAMETERS:
            self._values[p.name] = p.start
        for s in self.INPUTS:
            self._values[s.name] = float(s.start)
        for s in self.OUTPUTS:
            self._values[s.name] = 0.0
        # the adapter (after this class in the method order) registers the variables with
        # pythonfmu / pythonfmu3 and fills self._by_vr
        self._register_variables()  # type: ignore[attr-defined]

    # ---------------------------------------------------------------- hooks

    def _start(self, params: Mapping[str, Any], start_time: float) -> Mapping[str, float]:
        """Build the model from checked parameters; return the outputs at ``start_time``."""
        raise NotImplementedError

    def _step(self, t: float, dt: float, inputs: Mapping[str, float]) -> Mapping[str, float]:
        """Advance the model from ``t`` by ``dt`` [s]; return the outputs at ``t + dt``."""
        raise NotImplementedError

    def _output_order(self) -> tuple[str, ...] | None:
        """Names of the vector :meth:`_step_values` returns, when the model offers one
        (after :meth:`_start`); None: :meth:`_step` only."""
        return None

    def _step_values(self, t: float, dt: float, inputs: Mapping[str, float]) -> Any:
        """:meth:`_step` with the outputs as one vector in :meth:`_output_order`."""
        raise NotImplementedError

    def _outputs_now(self, t: float, inputs: Mapping[str, float]) -> Mapping[str, float]:
        """Outputs at ``t`` for new inputs (direct feedthrough only)."""
        raise NotImplementedError

    def _save_model(self) -> bytes:
        """The model's complete state as bytes."""
        raise NotImplementedError

    def _load_model(self, data: bytes) -> None:
        """Restore the model's state from :meth:`_save_model` bytes (model already built)."""
        raise NotImplementedError

    def _check_parameters(self, params: Mapping[str, Any]) -> None:
        """Check parameter values beyond type and bounds; raise SlaveError naming one."""

    def _end(self) -> None:
        """Called by ``terminate`` after stepping (e.g. to write a result file); no-op."""

    def _request_end(self, reason: str) -> None:
        """Ask the host to end the simulation after the current step (from ``_step``).

        FMI 3.0 says so with ``terminateSimulation``; FMI 2.0 has no way to, so there the
        reason is logged as a warning and the run goes on.
        """
        self._end_requested = reason

    # ---------------------------------------------------------------- error handling

    def _fail(self, message: str) -> None:
        """Log ``message`` with status error and put the instance into the error state."""
        self._error = message
        self._phase = Phase.ERROR
        self.log(f"{self.instance_name}: {message}", self._ERROR_STATUS)

    def _warn(self, message: str) -> None:
        """Log ``message`` with status warning (hosts show it without debug logging)."""
        self.log(f"{self.instance_name}: {message}", self._WARNING_STATUS)

    def _guarded(self, what: str | float, fn: Any, *args: Any) -> Any:
        """``fn(*args)``, any exception logged as an error naming ``what`` (a text, or the
        model time [s] for ``"t = ... s"``, formatted only when it fails)."""
        try:
            return fn(*args)
        except Exception as exc:
            self._failed(what, exc)
        return None

    def _failed(self, what: str | float, exc: Exception) -> None:
        """:meth:`_fail` with the message of an exception raised while doing ``what``."""
        if isinstance(exc, SlaveError):
            self._fail(str(exc))
        elif isinstance(exc, (ValueError, OSError, LookupError, ArithmeticError,
                              RuntimeError)):
            # the model's own errors (ParameterError, DataFileError, StepError) name
            # what and where; keep their message
            self._fail(f"{_what(what)}: {exc}")
        else:  # anything else is a bug; still never a crash of the host
            self._fail(f"{_what(what)}: internal error {type(exc).__name__}: {exc}")

    # ---------------------------------------------------------------- FMI entry points

    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        """Remember the start time [s]."""
        if self._phase is not Phase.INSTANTIATED:
            return
        if not math.isfinite(start_time):
            self._fail(f"setup_experiment: start time {start_time!r} is not finite")
            return
        self._time = float(start_time)

    def enter_initialization_mode(self) -> None:
        """Parameters and inputs may now be set; outputs are computed when first read."""
        if self._phase is Phase.INSTANTIATED:
            self._phase = Phase.INITIALISATION

    def exit_initialization_mode(self) -> None:
        """Check parameters and build the model (again, if parameters changed since)."""
        if self._phase is Phase.ERROR:
            self._fail(f"initialisation failed: {self._error}")
            return
        if self._phase is not Phase.INITIALISATION:
            self._fail(f"exit_initialization_mode called in phase {self._phase.value}")
            return
        if self._guarded("initialisation", self._ensure_started) is not None:
            self._phase = Phase.STEPPING

    def _parameter_values(self) -> dict[str, Any]:
        return {name: self._values[name] for name in self._params}

    def _ensure_started(self) -> bool:
        params = self._parameter_values()
        if self._started_with == params:
            return True
        for p in self.PARAMETERS:
            _check_parameter(p, params[p.name])
        self._check_parameters(params)
        outputs = self._start(params, self._time)
        # the model's vector in this slave's output order: the step stores it as it is
        self._vector_step = self._output_order() == self._output_names
        self._started_with = dict(params)
        self._store_outputs(outputs, self._time)
        self._inputs_dirty = bool(self.FEEDTHROUGH)
        return True

    def _store_outputs(self, outputs: Mapping[str, float], t: float) -> None:
        self._output_vector, self._outputs_pending = None, False
        names = self._output_names
        values = list(map(float, self._output_getter(outputs)))  # C loops, ~200 a step
        if math.isfinite(sum(values)):  # one test for all (an overflow goes the long way)
            self._values.update(zip(names, values, strict=True))
            return
        for s in self.OUTPUTS:
            value = float(outputs[s.name])
            if not math.isfinite(value):
                raise SlaveError(f"t = {t:.9g} s: output '{s.name}' is {value!r} (divergence)")
            self._values[s.name] = value

    def _checked_step(self, current_time: float, step_size: float) -> bool:
        """Advance by ``step_size`` [s] from ``current_time``; refuse a bad or mistimed step.

        The adapter's ``do_step`` calls this and reports False as the version's error.
        """
        if self._phase is Phase.ERROR:
            self._fail(f"doStep refused: the instance is in error state ({self._error}); "
                       f"call {self.FMI}Reset or restore a saved FMU state")
            return False
        if self._phase is not Phase.STEPPING:
            self._fail(f"doStep refused in phase {self._phase.value}: "
                       f"call {self.FMI}ExitInitializationMode first")
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):
            self._fail(f"doStep refused at t = {current_time!r} s: "
                       f"step size {step_size!r} s must be positive and finite")
            return False
        if not math.isfinite(current_time) or abs(current_time - self._time) > (
            _relative_time_tolerance(self._time)
        ):
            self._fail(f"doStep refused: communication point {current_time!r} s does not "
                       f"match the instance time {self._time!r} s")
            return False
        result = self._guarded(current_time, self._do_step, current_time, step_size)
        return result is not None

    def _exchange_step(self, names: tuple[str, ...], values: list[float], t: float,
                       dt: float) -> tuple[bool, Any]:
        """The set and the step of a host's per-step calls made as one, once
        :meth:`_exchange_ready` said they may be (``names`` its answer, ``values`` the inputs
        as floats): the inputs stored as ``set_real`` stores them, then what ``do_step`` does
        after its checks (:meth:`_checked_step`, :meth:`_guarded`, :meth:`_do_step`), written
        out. Returns whether the step was ok and the outputs as ``_output_array`` then gives
        them (None: read them with ``get_real``)."""
        self._values.update(zip(names, values, strict=True))
        self._end_requested = ""
        try:  # _do_step's vector step under _guarded
            self._take_vector(self._step_values(t, dt, dict(zip(names, values, strict=True))),
                              t + dt)
            self._inputs_dirty = False
        except Exception as exc:  # as _guarded reports it
            self._failed(t, exc)
            return False, None
        return True, self._output_vector

    def _exchange_ready(self, vin: list[int], values: list[float], t: float, dt: float,
                        vout: list[int]) -> tuple[str, ...] | None:
        """The input names when a host's per-step calls ``set_real(vin, values)``,
        ``do_step(t, dt)`` and ``_output_array(vout)`` may be made as one
        (:meth:`_exchange` of the adapter, issue 14): every input set, in port order, finite
        and within bounds, the instance stepping at ``t`` with a step that
        :meth:`_checked_step` takes, all the outputs read as the model's vector, no direct
        feedthrough. None otherwise (the calls one by one then say what is wrong); nothing is
        changed either way.
        """
        plan = self._exchange_plan
        if plan is None or plan[0] is not vin or plan[1] is not vout:
            plan = self._exchange_plan = (vin, vout, self._make_exchange_plan(vin, vout))
        found = plan[2]
        if (found is None or not FAST_ACCESS or not self._vector_step
                or self._phase is not Phase.STEPPING or len(values) != len(found[0])):
            return None
        names, lows, highs = found
        if not (math.isfinite(sum(values)) and all(map(operator.le, lows, values))
                and all(map(operator.le, values, highs))):
            return None
        if not (math.isfinite(dt) and dt > 0.0 and math.isfinite(t)) or abs(
                t - self._time) > _relative_time_tolerance(self._time):
            return None
        return names

    def _make_exchange_plan(self, vin: list[int], vout: list[int]
                            ) -> tuple[tuple[str, ...], tuple[float, ...],
                                       tuple[float, ...]] | None:
        """Names and bounds of :meth:`_exchange_ready`'s inputs, or None when ``vin`` and
        ``vout`` are not every input and every output in port order (or there is feedthrough)."""
        if self.FEEDTHROUGH:
            return None
        found = self._set_plan(vin)
        outputs = self._get_plan(vout, "Real")
        if (found is None or found[0] != tuple(self._inputs) or outputs is None
                or outputs[0] != self._output_names):
            return None
        return found

    def _do_step(self, t: float, dt: float, inputs: dict[str, float] | None = None) -> bool:
        if inputs is None:
            inputs = {name: self._values[name] for name in self._inputs}
        if FAST_ACCESS and self._vector_step:
            # raises: the last outputs stay
            self._take_vector(self._step_values(t, dt, inputs), t + dt)
        else:
            outputs = self._step(t, dt, inputs)
            self._time = t + dt
            self._store_outputs(outputs, self._time)
        self._inputs_dirty = False
        return True

    def _take_vector(self, vector: Any, t: float) -> None:
        """The model's step outputs ``vector`` (in output order) at the new time ``t`` [s]:
        kept as the output vector when it is float64, whole and finite (written into the value
        dict when a value is read, :meth:`_sync_outputs`), else stored now over the last ones
        (a non-finite output is named)."""
        self._time = t
        if ((vector.dtype is _FLOAT64 or vector.dtype == _FLOAT64)
                and vector.shape == self._vector_shape and math.isfinite(_sum(vector))):
            self._output_vector, self._outputs_pending = vector, True
        else:
            self._sync_outputs()
            self._output_vector = None
            self._store_output_list(vector.tolist(), t)

    def _sync_outputs(self) -> None:
        """Write the last step's output vector into the value dict if it is not yet there
        (done when a value is read, not at every step: an in-process host reads the vector)."""
        if self._outputs_pending:
            self._outputs_pending = False
            self._values.update(zip(self._output_names, self._output_vector.tolist(),
                                    strict=True))

    def _store_output_list(self, values: list[float], t: float) -> None:
        """:meth:`_store_outputs` for the outputs as a list of floats in output order."""
        if math.isfinite(sum(values)):
            self._values.update(zip(self._output_names, values, strict=True))
            return
        self._store_outputs(dict(zip(self._output_names, values, strict=True)), t)

    def terminate(self) -> None:
        """End the run (the model's :meth:`_end` first); only reset or free may follow."""
        if self._phase is Phase.STEPPING:
            self._guarded("termination", self._end)
        if self._phase is not Phase.ERROR:
            self._phase = Phase.TERMINATED

    # ---------------------------------------------------------------- variable access

    def _refresh_outputs(self) -> None:
        if self._phase is Phase.INITIALISATION:
            self._guarded("initialisation", self._ensure_started)
        if self._inputs_dirty and self._phase in (Phase.INITIALISATION, Phase.STEPPING):
            inputs = {name: self._values[name] for name in self._inputs}
            outputs = self._guarded(f"t = {self._time:.9g} s", self._outputs_now, self._time,
                                    inputs)
            if outputs is not None:
                self._guarded(f"t = {self._time:.9g} s", self._store_outputs, outputs,
                              self._time)
            self._inputs_dirty = False

    def _output_array(self, vrs: list[int]) -> Any:
        """The Real outputs ``vrs`` as one new float64 array, when ``vrs`` are all the outputs in
        port order and the model's last step gave them as one vector (the in-process host's
        per-step read, issue 14): the vector itself, whose values the outputs are (the value
        dict gets them when a value is read), so the same values as :meth:`_get` gives. None
        otherwise: read them with ``get_real``.
        The caller must not write to the array.
        """
        if not FAST_ACCESS:
            return None
        self._refresh_outputs()  # as a get of outputs does (recomputes only with feedthrough)
        vector = self._output_vector
        if vector is None:
            return None
        if vrs != self._vector_vrs:
            plan = self._get_plan(vrs, "Real")
            if plan is None or plan[0] != self._output_names:
                return None
            self._vector_vrs = list(vrs)
        return vector

    def _get(self, vrs: Sequence[int], type_: str) -> list[Any]:
        """Values of the variables ``vrs`` (an array contributes all its elements)."""
        self._sync_outputs()
        if FAST_ACCESS:
            key = (type_, *vrs)
            if key not in self._get_plans:
                self._get_plans[key] = self._get_plan(vrs, type_)
            plan = self._get_plans[key]
            if plan is not None:
                names, reads_output, floats = plan
                if reads_output:
                    self._refresh_outputs()
                if floats is not None:  # Python floats already: one C loop, no conversion
                    return floats(self._values)
                values, convert = self._values, _PY_TYPES[type_]
                return [convert(values[name]) for name in names]
        declared = [self._by_vr.get(vr) for vr in vrs]
        if any(d is not None and d.kind == "output" for d in declared):
            self._refresh_outputs()
        out: list[Any] = []
        for vr, d in zip(vrs, declared, strict=True):
            if d is None or d.type != type_:
                self._fail(f"get: value reference {vr} is not a variable of type {type_}")
                out.append(_PY_TYPES[type_]() if type_ != "Real" else math.nan)
            elif d.kind == "independent":
                out.append(self._time)
            else:
                out.extend(_PY_TYPES[type_](self._values[name]) for name in d.names)
        return out

    def _get_plan(self, vrs: Sequence[int], type_: str
                  ) -> tuple[tuple[str, ...], bool, Any] | None:
        """Element names, whether an output is read and, for Real inputs and outputs, a reader
        of their values as they are stored, for a get :meth:`_get` may serve from the value
        dict alone; None when the general path must answer."""
        declared = [self._by_vr.get(vr) for vr in vrs]
        if any(d is None or d.type != type_ or d.kind == "independent" for d in declared):
            return None
        names = tuple(name for d in declared for name in d.names)  # type: ignore[union-attr]
        # inputs and outputs hold Python floats (set_one, store_outputs): read as they are
        floats = _list_getter(names) if type_ == "Real" and all(
            d.kind in ("input", "output") for d in declared) else None  # type: ignore[union-attr]
        return names, any(d.kind == "output" for d in declared), floats  # type: ignore[union-attr]

    def _set(self, vrs: Sequence[int], values: Sequence[Any], type_: str) -> None:
        """Set the variables ``vrs`` from ``values`` (an array takes as many as it has)."""
        if FAST_ACCESS and type_ == "Real":
            key = tuple(vrs)
            plan = self._set_plans.get(key, _NO_PLAN)
            if plan is _NO_PLAN:
                plan = self._set_plans[key] = self._set_plan(vrs)
            if plan is not None and len(values) == len(plan[0]):
                names, lows, highs = plan
                floats = list(map(float, values))
                # all finite and within bounds: stored as the general path stores them;
                # anything else goes the general way, which says what is wrong
                if (math.isfinite(sum(floats)) and all(map(operator.le, lows, floats))
                        and all(map(operator.le, floats, highs))):
                    self._values.update(zip(names, floats, strict=True))
                    if self.FEEDTHROUGH:
                        self._inputs_dirty = True
                    return
        offset = 0
        for vr in vrs:
            d = self._by_vr.get(vr)
            if d is None or d.type != type_:
                self._fail(f"set: value reference {vr} is not a variable of type {type_}")
                return
            chunk = values[offset : offset + len(d.names)]
            offset += len(d.names)
            if len(chunk) != len(d.names):
                self._fail(f"set: {len(chunk)} values for '{d.names[0]}' with "
                           f"{len(d.names)} elements")
                return
            for name, value in zip(d.names, chunk, strict=True):
                if not self._set_one(name, d.kind, value, type_):
                    return

    def _set_plan(self, vrs: Sequence[int]) -> tuple[tuple[str, ...], tuple[float, ...],
                                                     tuple[float, ...]] | None:
        """Element names and bounds for a set of Real inputs only (the host's per-step write),
        which :meth:`_set` may store after one finiteness and bounds test; None otherwise."""
        declared = [self._by_vr.get(vr) for vr in vrs]
        if any(d is None or d.type != "Real" or d.kind != "input" for d in declared):
            return None
        names = tuple(name for d in declared for name in d.names)  # type: ignore[union-attr]
        signals = [self._inputs[name] for name in names]
        lows = tuple(-math.inf if g.min is None else float(g.min) for g in signals)
        highs = tuple(math.inf if g.max is None else float(g.max) for g in signals)
        return names, lows, highs

    def _set_one(self, name: str, kind: str, value: Any, type_: str) -> bool:
        if kind == "independent":
            # FMI 3.0: pythonfmu3 drops fmi3EnterInitializationMode's start time; the shim
            # passes it by setting the independent variable before initialisation
            if self._phase is not Phase.INSTANTIATED:
                self._fail(f"set: the independent variable '{name}' cannot be set")
                return False
            self.setup_experiment(float(value))
            return self._phase is not Phase.ERROR
        if kind == "output":
            self._fail(f"set: '{name}' is an output and cannot be set")
            return False
        if kind == "parameter" and self._phase not in (Phase.INSTANTIATED, Phase.INITIALISATION):
            self._fail(f"set: parameter '{name}' is fixed after initialisation "
                       f"(phase {self._phase.value}); call {self.FMI}Reset to change it")
            return False
        if kind == "input":
            value = float(value)
            signal = self._inputs[name]
            if not math.isfinite(value):
                self._fail(f"t = {self._time:.9g} s: input '{name}' set to {value!r}; "
                           "inputs must be finite")
                return False
            if (signal.min is not None and value < signal.min) or (
                signal.max is not None and value > signal.max
            ):
                self._fail(f"t = {self._time:.9g} s: input '{name}' = {value!r} "
                           f"{signal.unit} is outside [{signal.min}, {signal.max}]")
                return False
            self._inputs_dirty = self._inputs_dirty or bool(self.FEEDTHROUGH)
        self._values[name] = _PY_TYPES[type_](value)
        return True

    # ---------------------------------------------------------------- FMU state

    def _state_call(self, verb: str) -> str:
        # fmi2GetFMUstate / fmi3GetFMUState: the versions spell it differently
        return f"{self.FMI}{verb}FMU{'state' if self.FMI == 'fmi2' else 'State'}"

    def _get_fmu_state(self) -> Snapshot | None:
        try:
            self._sync_outputs()
            model = self._save_model() if self._started_with is not None else b""
            return Snapshot(
                type(self).__name__,
                {
                    "time": self._time,
                    "phase": self._phase.value,
                    "error": self._error,
                    "values": dict(self._values),
                    "started_with": self._started_with,
                    "inputs_dirty": self._inputs_dirty,
                },
                bytes(model),
            )
        except Exception as exc:
            self._fail(f"{self._state_call('Get')}: {type(exc).__name__}: {exc}")
            return None

    def _set_fmu_state(self, state: Snapshot | None) -> None:
        try:
            if not isinstance(state, Snapshot):
                raise SnapshotError(f"{self._state_call('Set')}: not an FMU state of this FMU")
            if state.model_identifier != type(self).__name__:
                raise SnapshotError(
                    f"{self._state_call('Set')}: state of '{state.model_identifier}', "
                    f"not of '{type(self).__name__}'"
                )
            a = state.adapter
            started_with = a["started_with"]
            if started_with is not None and started_with != self._started_with:
                # a fresh (or reset, or differently parametrised) instance: build the model
                # with the saved parameters first, then overwrite its state
                self._start(started_with, float(a["time"]))
                self._vector_step = self._output_order() == self._output_names
                self._started_with = dict(started_with)
            if started_with is not None:
                self._load_model(state.model)
            self._output_vector, self._outputs_pending = None, False
            self._values.update(a["values"])
            self._time = float(a["time"])
            self._phase = Phase(a["phase"])
            self._error = a["error"]
            self._inputs_dirty = bool(a["inputs_dirty"])
        except Exception as exc:
            self._fail(f"{exc}" if isinstance(exc, SnapshotError)
                       else f"{self._state_call('Set')}: {type(exc).__name__}: {exc}")

    @staticmethod
    def _fmu_state_to_bytes(state: Snapshot) -> bytes:
        # called on the class (no instance to log to): a state that cannot be written
        # becomes bytes that deserializing + setting the FMU state refuse with a message
        try:
            return state.to_bytes()
        except Exception as exc:
            return b"unserializable FMU state: " + str(exc).encode()

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> Snapshot:
        # pythonfmu calls this on the class, without an instance to log to; a bad buffer
        # becomes an empty state that setting the FMU state then refuses with a message
        try:
            return Snapshot.from_bytes(data)
        except SnapshotError as exc:
            return Snapshot("<invalid: " + str(exc) + ">", {}, b"")


_FLOAT64 = np.dtype(np.float64)
_sum = np.add.reduce  # ndarray.sum without its Python wrapper (a call per step)


def _what(what: str | float) -> str:
    """What :meth:`GuardedSlave._guarded` was doing, for a message: the text, or a model time
    [s] as ``"t = ... s"``."""
    return what if isinstance(what, str) else f"t = {what:.9g} s"


def _check_parameter(p: Parameter, value: Any) -> None:
    """Type, finiteness, bounds and choices of one parameter; raise SlaveError naming it."""
    if p.type == "Real":
        if p.optional and math.isnan(value):
            return
        if not math.isfinite(value):
            raise SlaveError(f"parameter '{p.name}' = {value!r} is not finite")
    if p.type in ("Real", "Integer"):
        if p.min is not None and value < p.min:
            raise SlaveError(f"parameter '{p.name}' = {value!r} {p.unit or ''} is below its "
                             f"minimum {p.min}")
        if p.max is not None and value > p.max:
            raise SlaveError(f"parameter '{p.name}' = {value!r} {p.unit or ''} is above its "
                             f"maximum {p.max}")
    if p.type == "String" and p.choices and value not in p.choices:
        raise SlaveError(f"parameter '{p.name}' = {value!r} is not one of {list(p.choices)}")


def _dedupe_sys_path() -> None:
    # pythonfmu inserts the resources folder at each instantiation: keep one copy
    seen: set[str] = set()
    sys.path[:] = [p for p in sys.path if not (p in seen or seen.add(p))]
