"""An FMI 2.0 co-simulation FMU as a component, over fmpy's low-level API (``FMU2Slave``).

Value references are read from the model description once; the hot calls (set inputs,
do step, get outputs) go straight to the FMI functions with preallocated ctypes buffers.
Every FMI status worse than *warning* becomes a :class:`~cosim.errors.StepError` in one place
(:meth:`FmuComponent._fail`) carrying the messages the FMU logged.

FMI 2.0 statuses as the standard has them: ``fmi2Warning`` is logged (and counted in
:attr:`FmuComponent.warnings`); ``fmi2Discard`` from ``fmi2DoStep`` with ``fmi2Terminated``
true is the FMU ending the simulation, a :class:`~cosim.components.base.ComponentTerminated`
at its ``fmi2LastSuccessfulTime``; without termination a
:class:`~cosim.components.base.StepDiscarded` (the master may retry smaller); ``fmi2Pending``
(an asynchronous ``fmi2DoStep``) is refused with ``fmi2CancelStep``: this master steps
synchronously. Every FMI 2.0 type couples: Real, Integer, Boolean, Enumeration (as its
integer) and String (as a code of :data:`~cosim.components.base.STRINGS`). Messages reach
this instance's log through :mod:`cosim.components.fmi_logging`, which routes by instance.

pythonfmu specifics
-------------------
* pythonfmu forwards the Python exception text and ``self.log`` messages to the logger
  callback only when the instance is created with logging on, so instances are always
  created with ``loggingOn=True`` and a collecting logger callback.
* pythonfmu 0.7 over-releases the slave module's namespace at each instantiation; the
  component adds the missing reference (see ``_balance_pythonfmu_reference``).
* pythonfmu imports the FMU's Python module *by name*; a second FMU whose module has the same
  name but different code would silently reuse the first one from ``sys.modules``. Loading
  such a second FMU is refused with an error naming both files.
* :meth:`FmuComponent.terminate` calls ``fmi2Terminate``, ``fmi2FreeInstance``, unloads the
  shared library and removes the extracted folder. After an ``fmi2Fatal`` (pythonfmu's answer
  to any Python exception) it does none of these but leaves the instance loaded: pythonfmu
  has already dropped the instance's Python object, and freeing it then has crashed the
  process.
"""

from __future__ import annotations

import ctypes
import hashlib
import logging
import math
import shutil
import sys
import tempfile
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2Boolean,
    fmi2False,
    fmi2Integer,
    fmi2LastSuccessfulTime,
    fmi2Real,
    fmi2String,
    fmi2Terminated,
    fmi2True,
    fmi2ValueReference,
)

from ..errors import CosimError, ParameterError, StepError, WiringError
from .base import (
    PORT_TYPES,
    STRINGS,
    Causality,
    Component,
    ComponentTerminated,
    PortSpec,
    StepDiscarded,
)
from .fmi_logging import callbacks_for
from .fmu_inprocess import InProcessFmu, in_process_class, is_ours

_log = logging.getLogger("cosim.fmu")

_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
_WARNING = 1
_DISCARD = 2
_FATAL = 4
_PENDING = 5
_KEEP_MESSAGES = 200

#: Read and write an all-Real port list in one direct ctypes call on its value buffer (no
#: fmpy call wrapper, no index gather/scatter); off: the general per-type path. Both make the
#: same FMI calls with the same values (issue 14: the per-macro-step cost of the chain).
FAST_ACCESS = True

#: Run an FMI 2.0 FMU this project built in process: its slave's Python methods called
#: directly instead of through fmpy, the native shim and pythonfmu's C++ layer (the same
#: calls, values and statuses; :mod:`.fmu_inprocess`). Off, or for any other FMU: the shared
#: library (issue 14: the per-macro-step cost of the chain).
IN_PROCESS = True


class FmuLoadError(CosimError):
    """An FMU file cannot be used (missing, not FMI 2.0 co-simulation, module clash, ...)."""

    def __init__(self, path: str | Path, message: str) -> None:
        self.path, self.message = str(path), message
        super().__init__(f"{path}: {message}")


def _check_value(where: str, spec: PortSpec, value: Any) -> Any:
    """Return ``value`` converted to the port's FMI type, or raise naming the port."""
    kind = spec.type
    if kind == "Real":
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
            raise ParameterError(where, spec.name, f"is Real, got {value!r}")
        if not math.isfinite(float(value)):
            raise ParameterError(where, spec.name, f"must be finite, got {value!r}")
        return float(value)
    if kind in ("Integer", "Enumeration"):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ParameterError(where, spec.name, f"is {kind}, got {value!r}")
        return int(value)
    if kind == "Boolean":
        if not isinstance(value, (bool, np.bool_)):
            raise ParameterError(where, spec.name, f"is Boolean, got {value!r}")
        return bool(value)
    if kind == "String":
        if not isinstance(value, str):
            raise ParameterError(where, spec.name, f"is String, got {value!r}")
        return value
    raise ParameterError(where, spec.name, f"has unsupported type {kind}")


class FmuComponent(Component):
    """An FMI 2.0 co-simulation FMU stepped by the master.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.
    name : str, optional
        Instance name; the model identifier by default.
    parameters : mapping, optional
        Start values of parameters by name, type-checked against the model description.
    feedthrough : mapping of str to sequence of str, optional
        Declares, per output, the inputs it depends on directly, overriding the model
        description (useful for FMUs that do not declare dependencies: FMI 2.0 then says
        "depends on every input", which can make the master see an algebraic loop).
    start : mapping, optional
        Start values of inputs by name (an unconnected input keeps it for the whole run).

    Raises
    ------
    FmuLoadError
        If the file is missing, not FMI 2.0 co-simulation, or its pythonfmu module clashes.
    """

    #: pythonfmu module name -> (sha256 of its source, FMU that first used it)
    _python_modules: ClassVar[dict[str, tuple[str, str]]] = {}
    #: Instances that reported "fatal": kept referenced, never freed (see terminate).
    _leaked: ClassVar[list[FMU2Slave]] = []

    def __init__(
        self,
        path: str | Path,
        name: str | None = None,
        parameters: Mapping[str, Any] | None = None,
        feedthrough: Mapping[str, Sequence[str]] | None = None,
        start: Mapping[str, Any] | None = None,
    ) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise FmuLoadError(self.path, "no such FMU file")
        try:
            md = read_model_description(str(self.path), validate=True)
        except Exception as exc:  # fmpy raises plain exceptions for unreadable XML
            raise FmuLoadError(self.path, f"unreadable model description: {exc}") from exc
        if not str(md.fmiVersion).startswith("2.") or md.coSimulation is None:
            raise FmuLoadError(
                self.path, f"need an FMI 2.0 co-simulation FMU, got FMI {md.fmiVersion} "
                f"{'co-simulation' if md.coSimulation else 'model exchange only'}"
            )
        super().__init__(name or md.coSimulation.modelIdentifier)
        self.model_description = md
        self._check_python_module()
        self._ours = self._python_module is not None and is_ours(self.path)
        #: Whether the last initialise took the in-process path.
        self.in_process = False
        self._variables = {v.name: v for v in md.modelVariables}
        self._set_ports(self._read_ports(md, feedthrough or {}))

        self._vr = {v.name: v.valueReference for v in md.modelVariables}
        self._in_vr = _VrBuffers(self.inputs, self._vr)
        self._out_vr = _VrBuffers(self.outputs, self._vr)
        self._pending_parameters: dict[str, Any] = {}
        self._parameter_values: dict[str, Any] = {}
        self._fmu: FMU2Slave | None = None
        self._one_call: tuple[Any, list[int], list[int]] | None = None
        self._unzip_dir: str | None = None
        self._fatal = False
        self._time = 0.0
        self.messages: list[tuple[str, str, str]] = []  # (status, category, message)
        self._new_messages: list[tuple[str, str, str]] = []
        self.warnings = 0  # fmi2Warning returns seen
        self._callbacks, self._route = callbacks_for(self.name, self._receive)
        for pname, value in (parameters or {}).items():
            self.set_parameter(pname, value)
        for iname, value in (start or {}).items():
            self.set_start(iname, value)

    # -- model description -----------------------------------------------------------------
    def _read_ports(
        self, md: Any, feedthrough: Mapping[str, Sequence[str]]
    ) -> list[PortSpec]:
        inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        deps: dict[str, tuple[str, ...] | None] = {}
        for unknown in md.outputs:
            if unknown.dependencies is None:
                deps[unknown.variable.name] = None
            else:
                deps[unknown.variable.name] = tuple(
                    d.name for d in unknown.dependencies if d.causality == "input"
                )
        for out, ins in feedthrough.items():
            unknown_inputs = [i for i in ins if i not in inputs]
            if unknown_inputs:
                raise WiringError(
                    f"{self.name}: feedthrough of '{out}' names unknown inputs {unknown_inputs}"
                )
            deps[out] = tuple(ins)
        ports = []
        for v in md.modelVariables:
            if v.causality not in ("input", "output", "parameter"):
                continue
            if v.type not in PORT_TYPES:
                raise FmuLoadError(self.path, f"{v.causality} '{v.name}' has type {v.type}, "
                                   f"not an FMI 2.0 type ({', '.join(PORT_TYPES)})")
            declared = v.declaredType
            unit = v.unit or (getattr(declared, "unit", None) if declared is not None else None)
            ports.append(
                PortSpec(
                    name=v.name,
                    causality=Causality(v.causality),
                    unit=unit or "",
                    depends_on=deps.get(v.name, None) if v.causality == "output" else (),
                    start=v.start,
                    type=v.type,
                    tunable=v.variability == "tunable",
                    description=v.description or "",
                    declared_type=declared.name if declared is not None else "",
                )
            )
        unknown_outs = [o for o in feedthrough if o not in {p.name for p in ports}]
        if unknown_outs:
            raise WiringError(f"{self.name}: feedthrough names unknown outputs {unknown_outs}")
        return ports

    def _check_python_module(self) -> None:
        """Refuse a pythonfmu FMU whose module name is taken by different code."""
        self._python_module: str | None = None
        with zipfile.ZipFile(self.path) as zf:
            names = set(zf.namelist())
            if "resources/slavemodule.txt" not in names:
                return  # not a pythonfmu FMU
            module = zf.read("resources/slavemodule.txt").decode().strip()
            self._python_module = module
            source = f"resources/{module}.py"
            digest = hashlib.sha256(zf.read(source)).hexdigest() if source in names else ""
        known = self._python_modules.setdefault(module, (digest, str(self.path)))
        if known[0] != digest:
            raise FmuLoadError(
                self.path,
                f"its Python module '{module}' has the same name as the one of {known[1]} but "
                "different code; pythonfmu imports modules by name, so the second would run "
                "the first one's code. Rename one module.",
            )

    def _balance_pythonfmu_reference(self) -> None:
        """Give back the module-dict reference pythonfmu 0.7 drops at each instantiation.

        pythonfmu executes the slave module's file in the module's namespace and then
        releases a reference to that dict it only borrowed; without a balancing reference the
        dict is eventually freed twice ("corrupted double-linked list" at exit). One extra
        reference per instance at most leaks a module namespace that lives as long as the
        process anyway.
        """
        module = sys.modules.get(self._python_module) if self._python_module else None
        if module is not None:
            ctypes.pythonapi.Py_IncRef(ctypes.py_object(vars(module)))

    # -- logging ------------------------------------------------------------------------
    def _receive(self, status: int, category: str, message: str) -> None:
        """One message of this instance (routed here by :mod:`.fmi_logging`)."""
        entry = (_STATUS[status] if 0 <= status < len(_STATUS) else str(status), category,
                 message)
        self._new_messages.append(entry)
        if status >= 1:
            _log.log(logging.WARNING if status == 1 else logging.ERROR,
                     "%s: [%s] %s", self.name, entry[0], entry[2])

    def _flush_messages(self) -> list[tuple[str, str, str]]:
        new, self._new_messages = self._new_messages, []
        self.messages.extend(new)
        del self.messages[:-_KEEP_MESSAGES]
        return new

    def _fail(self, exc: FMICallException, what: str) -> StepError:
        """The one place where an FMI status becomes our error, with the FMU's messages."""
        if exc.status >= _FATAL:
            self._fatal = True
        new = self._flush_messages()
        text = "; ".join(" ".join(m.split()) for s, _, m in new if s != "ok")
        text = text or "the FMU logged no message"  # one paragraph: newlines folded
        label = _STATUS[exc.status] if 0 <= exc.status < len(_STATUS) else str(exc.status)
        kind = StepDiscarded if exc.status == _DISCARD else StepError
        return kind(self._time, self.name, f"{what}: {exc.function} returned {label}: {text}")

    # -- parameters -------------------------------------------------------------------
    def set_parameter(self, name: str, value: Any) -> None:
        """Set a parameter by name, type-checked; after initialisation only tunable ones."""
        spec = self.port(name)
        if spec.causality is not Causality.PARAMETER:
            raise WiringError(
                f"{self.name}: '{name}' is an {spec.causality.value}, not a parameter"
            )
        value = _check_value(self.name, spec, value)
        if self._fmu is None:
            self._pending_parameters[name] = value
            self._parameter_values[name] = value
            return
        if not spec.tunable:
            raise WiringError(
                f"{self.name}: parameter '{name}' is not tunable; it can only be set before "
                "the run starts"
            )
        self._write(spec, value, "setting parameter")
        self._parameter_values[name] = value

    def set_start(self, name: str, value: Any) -> None:
        """Start value of an input (before the run), type-checked; it becomes the port's start.

        An input nobody feeds is held at this value for the whole run.
        """
        spec = self.port(name)
        if spec.causality is not Causality.INPUT:
            raise WiringError(f"{self.name}: '{name}' is an {spec.causality.value}, not an "
                              "input (parameters are set as parameters)")
        if self._fmu is not None:
            raise WiringError(f"{self.name}: start of '{name}' can only be set before the run")
        value = _check_value(self.name, spec, value)
        self._pending_parameters[name] = value
        self._set_ports([replace(p, start=value) if p.name == name else p for p in self.ports])

    def parameter_value(self, name: str) -> Any:
        """The value set last (before or during the run), else the model's start value."""
        if name in self._parameter_values:
            return self._parameter_values[name]
        return self.port(name).start

    def _write(self, spec: PortSpec, value: Any, what: str) -> None:
        assert self._fmu is not None
        fmu, vr = self._fmu, [self._vr[spec.name]]
        try:
            if spec.type == "Real":
                fmu.setReal(vr, [value])
            elif spec.type in ("Integer", "Enumeration"):
                fmu.setInteger(vr, [value])
            elif spec.type == "Boolean":
                fmu.setBoolean(vr, [value])
            else:
                fmu.setString(vr, [value])
        except FMICallException as exc:
            raise self._fail(exc, f"{what} '{spec.name}' = {value!r}") from None

    # -- life cycle -------------------------------------------------------------------
    @property
    def can_save_state(self) -> bool:
        """Whether the FMU declares ``canGetAndSetFMUstate``."""
        return bool(self.model_description.coSimulation.canGetAndSetFMUstate)

    @property
    def can_interpolate_inputs(self) -> bool:
        """Whether the FMU declares ``canInterpolateInputs`` (takes input derivatives)."""
        return bool(self.model_description.coSimulation.canInterpolateInputs)

    @property
    def can_vary_step(self) -> bool:
        """Whether the FMU declares ``canHandleVariableCommunicationStepSize``."""
        return bool(self.model_description.coSimulation.canHandleVariableCommunicationStepSize)

    def initialise(self, t0: float) -> None:
        """Extract, load and instantiate the FMU, set parameters, run its initialisation."""
        if self._fmu is not None:
            raise StepError(t0, self.name, "initialise called twice")
        md = self.model_description
        self._time = float(t0)
        self._unzip_dir = tempfile.mkdtemp(prefix=f"cosim_{self.name}_")
        extract(str(self.path), self._unzip_dir)
        if IN_PROCESS and self._ours:
            self._initialise_in_process(t0)
            return
        self.in_process = False
        try:
            fmu = FMU2Slave(
                guid=md.guid,
                unzipDirectory=self._unzip_dir,
                modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=self.name,
            )
        except Exception as exc:
            shutil.rmtree(self._unzip_dir, ignore_errors=True)
            raise FmuLoadError(self.path, f"cannot load the shared library: {exc}") from exc
        try:
            fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as exc:
            fmu.freeLibrary()
            shutil.rmtree(self._unzip_dir, ignore_errors=True)
            raise FmuLoadError(
                self.path, f"fmi2Instantiate failed: {self._flush_messages() or exc}"
            ) from exc
        self._fmu = fmu
        self._balance_pythonfmu_reference()
        self._start_instance(fmu, t0)

    def _initialise_in_process(self, t0: float) -> None:
        """The in-process path (:mod:`.fmu_inprocess`); the standard one if the slave class is
        not one of ours after all."""
        md = self.model_description
        assert self._unzip_dir is not None and self._python_module is not None
        resources = Path(self._unzip_dir) / "resources"
        try:
            cls = in_process_class(resources, self._python_module,
                                   md.coSimulation.modelIdentifier)
        except Exception as exc:
            shutil.rmtree(self._unzip_dir, ignore_errors=True)
            raise FmuLoadError(self.path, f"cannot import its Python module in process: "
                               f"{type(exc).__name__}: {exc}") from exc
        if cls is None:  # not a guarded slave: the shared library
            shutil.rmtree(self._unzip_dir, ignore_errors=True)
            self._unzip_dir, self._ours = None, False
            self.initialise(t0)
            return
        try:
            fmu = InProcessFmu(cls, self.name, resources, self._receive)
        except FMICallException as exc:
            shutil.rmtree(self._unzip_dir, ignore_errors=True)
            raise FmuLoadError(
                self.path, f"fmi2Instantiate failed: {self._flush_messages() or exc}"
            ) from exc
        self.in_process = True
        self._fmu = fmu  # type: ignore[assignment]
        self._start_instance(fmu, t0)

    def _start_instance(self, fmu: Any, t0: float) -> None:
        """Bind the value buffers, set up, set the parameters and initialise."""
        self._in_vr.bind(fmu)
        self._out_vr.bind(fmu)
        # in process with all inputs and outputs Real: the step's three calls in one
        ins, outs = self._in_vr.real_list, self._out_vr.real_list
        self._one_call = (None if ins is None or outs is None
                          or not hasattr(fmu, "exchange") else (fmu.exchange, ins, outs))
        try:
            fmu.setupExperiment(startTime=float(t0))
        except FMICallException as exc:
            raise self._fail(exc, "setting up the experiment") from None
        for pname, value in self._pending_parameters.items():
            self._write(self.port(pname), value, "setting parameter")
        try:
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
        except FMICallException as exc:
            raise self._fail(exc, "initialising") from None
        self._flush_messages()

    def set_inputs(self, values: np.ndarray) -> None:
        """Write all inputs (in :attr:`inputs` order) with one FMI call per type."""
        try:
            self._in_vr.write(values)
        except FMICallException as exc:
            raise self._fail(exc, "setting inputs") from None

    def do_step(self, t: float, h: float) -> None:
        """``fmi2DoStep`` from ``t`` [s] by ``h`` [s]; a failure becomes a StepError."""
        fmu = self._fmu
        assert fmu is not None, "initialise first"
        self._time = t
        try:
            status = fmu.fmi2DoStep(fmu.component, t, h,
                                    fmi2False if self.can_save_state else fmi2True)
        except FMICallException as exc:
            raise self._step_failed(exc, t, h) from None
        if status == _WARNING:
            self._warn(f"step [{t:.9g}, {t + h:.9g}] s")
        if self._new_messages:
            self._flush_messages()
        self._time = t + h

    def exchange(self, t: float, h: float, inputs: np.ndarray) -> np.ndarray:
        """:meth:`set_inputs`, :meth:`do_step`, :meth:`get_outputs` in one call: for an FMU of
        ours in process whose inputs and outputs are all Real
        (:meth:`.fmu_inprocess.InProcessFmu.exchange`, with :data:`FAST_ACCESS`), the same
        slave calls, values, statuses and errors; for any other FMU the three calls."""
        fast = self._one_call
        if fast is None or not FAST_ACCESS:
            return super().exchange(t, h, inputs)
        try:
            status, y = fast[0](fast[1], inputs.tolist(), t, h, fast[2])
        except FMICallException as exc:  # which call failed, as that call reports it
            if exc.function == "fmi2SetReal":
                raise self._fail(exc, "setting inputs") from None
            self._time = t
            if exc.function == "fmi2DoStep":
                raise self._step_failed(exc, t, h) from None
            self._time = t + h
            raise self._fail(exc, "reading outputs") from None
        if status == _WARNING:
            self._time = t
            self._warn(f"step [{t:.9g}, {t + h:.9g}] s")
        if self._new_messages:
            self._flush_messages()
        self._time = t + h
        return y

    def _warn(self, what: str) -> None:
        """``fmi2Warning``: the call succeeded; log it under this component with its messages."""
        self.warnings += 1
        text = "; ".join(" ".join(m.split()) for _, _, m in self._flush_messages()) or "no message"
        _log.warning("%s: %s returned warning: %s", self.name, what, text)

    def _step_failed(self, exc: FMICallException, t: float, h: float) -> StepError:
        """The error for a ``fmi2DoStep`` that did not return OK or warning."""
        fmu = self._fmu
        assert fmu is not None
        what = f"step [{t:.9g}, {t + h:.9g}] s"
        if exc.status == _PENDING:
            try:
                fmu.fmi2CancelStep(fmu.component)
            except FMICallException:
                pass
            self._time = t
            return StepError(t, self.name, f"{what}: fmi2DoStep returned pending (an "
                             "asynchronous step); this master steps synchronously and does not "
                             "wait for asynchronous FMUs (canRunAsynchronuously)")
        # An FMU that logged an error during the step failed, whatever it says about
        # termination (pythonfmu 0.7 reports fmi2Terminated after every do_step that
        # returned False, errors included).
        logged_error = any(m[0] in ("error", "fatal") for m in self._new_messages)
        if exc.status == _DISCARD and not logged_error and self._terminated():
            try:
                t_last = fmu.getRealStatus(fmi2LastSuccessfulTime)
            except FMICallException:
                t_last = t
            self._time = t_last
            text = "; ".join(" ".join(m.split()) for s, _, m in self._flush_messages()
                             if s != "ok")
            return ComponentTerminated(t_last, self.name, f"ended the simulation during {what}"
                                       + (f": {text}" if text else ""))
        self._time = t + h
        return self._fail(exc, what)

    def _terminated(self) -> bool:
        """``fmi2GetBooleanStatus(fmi2Terminated)``; False if the FMU cannot say."""
        fmu = self._fmu
        assert fmu is not None
        try:
            return bool(fmu.getBooleanStatus(fmi2Terminated))
        except (FMICallException, AttributeError):
            return False

    def set_input_derivatives(self, derivatives: np.ndarray) -> None:
        """``fmi2SetRealInputDerivatives`` (order 1) for the Real inputs, in input order.

        Parameters
        ----------
        derivatives : ndarray
            d/dt of every input over the next step (entries of non-Real inputs ignored)
            [input unit per s].
        """
        try:
            self._in_vr.write_derivatives(derivatives)
        except FMICallException as exc:
            raise self._fail(exc, "setting input derivatives") from None

    def get_outputs(self) -> np.ndarray:
        """All outputs (in :attr:`outputs` order) as floats."""
        try:
            return self._out_vr.read()
        except FMICallException as exc:
            raise self._fail(exc, "reading outputs") from None

    def save_state(self) -> object:
        """``fmi2GetFMUstate``: an opaque handle; free it with :meth:`discard_state`."""
        assert self._fmu is not None
        try:
            return (self._time, self._fmu.getFMUstate())
        except FMICallException as exc:
            raise self._fail(exc, "saving the state") from None

    def restore_state(self, state: object) -> None:
        """``fmi2SetFMUstate`` back to a saved handle."""
        assert self._fmu is not None
        time, handle = state  # type: ignore[misc]
        try:
            self._fmu.setFMUstate(handle)
        except FMICallException as exc:
            raise self._fail(exc, "restoring the state") from None
        self._time = time

    def discard_state(self, state: object) -> None:
        """``fmi2FreeFMUstate``."""
        if self._fmu is None:
            return
        _, handle = state  # type: ignore[misc]
        try:
            self._fmu.freeFMUstate(handle)
        except FMICallException as exc:
            raise self._fail(exc, "freeing a saved state") from None

    def terminate(self) -> None:
        """Terminate, free the instance, unload the library, delete the extracted files."""
        fmu, self._fmu, self._one_call = self._fmu, None, None
        if fmu is None:
            return
        try:
            if self._fatal:
                # pythonfmu 0.7 drops the instance's Python object on a fatal error; freeing
                # the instance afterwards has crashed the process in our tests, so after
                # "fatal" the instance and its library are left loaded (a bounded leak).
                _log.warning("%s: not freed after a fatal error (library stays loaded)",
                             self.name)
                self._leaked.append(fmu)
                return
            try:
                fmu.terminate()
            except FMICallException as exc:
                _log.error("%s", self._fail(exc, "terminating"))
            fmu.fmi2FreeInstance(fmu.component)
            fmu.freeLibrary()
        finally:
            self._flush_messages()
            if self._unzip_dir:
                shutil.rmtree(self._unzip_dir, ignore_errors=True)

    def __del__(self) -> None:  # a forgotten terminate must not leak the library
        try:
            self.terminate()
        except Exception:
            pass


class _VrBuffers:
    """Preallocated ctypes value-reference and value arrays for one direction, per type.

    Enumerations go through the Integer functions; Strings through the String functions
    and :data:`~cosim.components.base.STRINGS` (their codes in the value vector).
    """

    _CTYPES: ClassVar[dict[str, Any]] = {
        "Real": fmi2Real, "Integer": fmi2Integer, "Enumeration": fmi2Integer,
        "Boolean": fmi2Boolean, "String": fmi2String,
    }

    def __init__(self, ports: Sequence[PortSpec], vr: Mapping[str, int]) -> None:
        self.n = len(ports)
        self.groups: list[tuple[str, np.ndarray, Any, Any, Any]] = []
        for kind, ctype in self._CTYPES.items():
            idx = np.array([i for i, p in enumerate(ports) if p.type == kind], dtype=np.intp)
            if idx.size == 0:
                continue
            vrs = (fmi2ValueReference * idx.size)(*[vr[ports[i].name] for i in idx])
            vals = (ctype * idx.size)()
            view = None if kind == "String" else np.ctypeslib.as_array(vals)
            self.groups.append((kind, idx, vrs, vals, view))
        real = [g for g in self.groups if g[0] == "Real"]
        self._real = real[0] if real else None
        if self._real is not None:
            size = self._real[1].size
            self._orders = (fmi2Integer * size)(*([1] * size))
            self._derivatives = (fmi2Real * size)()
        self._fmu: FMU2Slave | None = None
        self._direct: tuple[Any, Any, int, Any, np.ndarray] | None = None
        self._py: tuple[Any, list[int]] | None = None
        self._py_groups: list[tuple[str, np.ndarray, list[int], Any]] = []

    def bind(self, fmu: FMU2Slave) -> None:
        self._fmu = fmu
        self._direct = None
        self._py = None
        if getattr(fmu, "in_process", False):  # one of ours, in process: Python lists
            self._py_groups = [(kind, idx, [int(v) for v in vrs], view)
                               for kind, idx, vrs, _, view in self.groups]
            if (len(self.groups) == 1 and self.groups[0][0] == "Real"
                    and np.array_equal(self.groups[0][1], np.arange(self.n))):
                self._py = (fmu, self._py_groups[0][2])
            return
        self._get = {"Real": fmu.fmi2GetReal, "Integer": fmu.fmi2GetInteger,
                     "Enumeration": fmu.fmi2GetInteger, "Boolean": fmu.fmi2GetBoolean,
                     "String": fmu.fmi2GetString}
        self._set = {"Real": fmu.fmi2SetReal, "Integer": fmu.fmi2SetInteger,
                     "Enumeration": fmu.fmi2SetInteger, "Boolean": fmu.fmi2SetBoolean,
                     "String": fmu.fmi2SetString}

        # all Real, in port order, no call logger: one raw ctypes call per direction
        if (len(self.groups) == 1 and self.groups[0][0] == "Real"
                and np.array_equal(self.groups[0][1], np.arange(self.n))
                and getattr(fmu, "fmiCallLogger", None) is None):
            _, idx, vrs, vals, view = self.groups[0]
            self._direct = (fmu._functions["fmi2GetReal"], fmu._functions["fmi2SetReal"],
                            idx.size, vrs, view)
            self._direct_values = vals

    @property
    def real_list(self) -> list[int] | None:
        """In process with every port Real, in port order: the value references as a list
        (what the in-process calls take); else None."""
        return None if self._py is None else self._py[1]

    def read(self) -> np.ndarray:
        py = self._py
        if py is not None:
            if FAST_ACCESS:  # the slave's output vector where it serves one
                return py[0].get_real_array(py[1])
            return np.array(py[0].get_real_list(py[1]), dtype=float)
        if getattr(self._fmu, "in_process", False):
            return self._read_in_process()
        direct = self._direct
        if FAST_ACCESS and direct is not None:
            status = direct[0](self._fmu.component, direct[3], direct[2],  # type: ignore[union-attr]
                               self._direct_values)
            if status > _WARNING:
                raise FMICallException(function="fmi2GetReal", status=status)
            return direct[4].copy()
        out = np.empty(self.n)
        comp = self._fmu.component  # type: ignore[union-attr]
        for kind, idx, vrs, vals, view in self.groups:
            self._get[kind](comp, vrs, len(idx), vals)
            if view is None:  # Strings: copied out at once (the FMU owns the buffers)
                out[idx] = [STRINGS.code((v or b"").decode(errors="replace")) for v in vals]
            else:
                out[idx] = view
        return out

    def _read_in_process(self) -> np.ndarray:
        out = np.empty(self.n)
        fmu = self._fmu
        for kind, idx, vrs, view in self._py_groups:
            got = fmu.get_list("Integer" if kind == "Enumeration" else kind, vrs)  # type: ignore[union-attr]
            if view is None:
                out[idx] = [STRINGS.code(v or "") for v in got]
            else:  # as through the C buffer: the FMI type's value, as a float
                out[idx] = np.array(got, dtype=view.dtype)
        return out

    def _write_in_process(self, values: np.ndarray) -> None:
        fmu = self._fmu
        for kind, idx, vrs, view in self._py_groups:
            if view is None:
                items: list[Any] = [STRINGS.text(code) for code in values[idx]]
            elif kind == "Real":
                items = values[idx].tolist()
            elif kind == "Boolean":
                items = [bool(v) for v in np.rint(values[idx]).astype(view.dtype).tolist()]
            else:
                items = np.rint(values[idx]).astype(view.dtype).tolist()
            fmu.set_list("Integer" if kind == "Enumeration" else kind, vrs, items)  # type: ignore[union-attr]

    def write(self, values: np.ndarray) -> None:
        py = self._py
        if py is not None:
            py[0].set_real_list(py[1], values.tolist())
            return
        if getattr(self._fmu, "in_process", False):
            self._write_in_process(values)
            return
        comp = self._fmu.component  # type: ignore[union-attr]
        direct = self._direct
        if FAST_ACCESS and direct is not None:
            direct[4][:] = values
            status = direct[1](comp, direct[3], direct[2], self._direct_values)
            if status > _WARNING:
                raise FMICallException(function="fmi2SetReal", status=status)
            return
        for kind, idx, vrs, vals, view in self.groups:
            if view is None:
                for j, code in enumerate(values[idx]):
                    vals[j] = STRINGS.text(code).encode()
            elif kind == "Real":
                view[:] = values[idx]
            else:
                view[:] = np.rint(values[idx]).astype(view.dtype)
            self._set[kind](comp, vrs, len(idx), vals)

    def write_derivatives(self, derivatives: np.ndarray) -> None:
        if self._real is None:
            return
        _, idx, vrs, _, _ = self._real
        np.ctypeslib.as_array(self._derivatives)[:] = derivatives[idx]
        fmu = self._fmu
        assert fmu is not None
        fmu.fmi2SetRealInputDerivatives(fmu.component, vrs, len(idx), self._orders,
                                        self._derivatives)
