"""The in-process path for FMI 2.0 FMUs this project built (issue 14).

An FMU built by ``fmus`` (pythonfmu 0.7 behind the native shim, a slave on
``fmi_support.guard.GuardedSlave``) runs Python inside the host's own interpreter anyway:
``fmi2DoStep`` goes through fmpy's ctypes wrapper, the shim, pythonfmu's C++ layer and back into
the slave's Python methods, and every value crosses as a ctypes buffer converted to a Python
list and back. :class:`InProcessFmu` calls the same slave methods directly, in the same order
and with the same Python floats, and keeps the shim's rules at the boundary:

* every message the slave logs during a call reaches the host's logger (the component is
  always created with logging on and no category filter, so the shim forwards all of them);
* a call during which an error was logged returns ``fmi2Error`` (a logged discard counts as
  an error), ``do_step`` returning False is ``fmi2Discard`` otherwise; a status worse than
  warning raises fmpy's :class:`~fmpy.fmi1.FMICallException` like fmpy's own call wrapper;
* a Python exception that escapes the slave (pythonfmu: ``fmi2Fatal``) is fatal, and every
  later call is refused, as the shim does;
* the status queries the shim does not support (``fmi2GetRealStatus``,
  ``fmi2GetBooleanStatus``) are errors with the shim's message.

So the results are those of the standard path bit for bit (``tests/e2e/test_inprocess_fmu.py``
runs a scenario both ways and compares the results files byte for byte). Only FMUs whose
resources carry this project's build stamp and whose slave class is a guarded slave take this
path (:func:`in_process_class`); any other FMU, and every FMU while
:data:`cosim.components.fmu.IN_PROCESS` is off, keeps the standard path.
"""

from __future__ import annotations

import importlib
import sys
import zipfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from fmpy.fmi1 import FMICallException

_OK, _WARNING, _DISCARD, _ERROR, _FATAL = 0, 1, 2, 3, 4

#: Files of the resources folder that mark an FMU built by this project's ``fmus`` builder.
_STAMP = ("resources/build_hash.txt", "resources/slavemodule.txt")


def is_ours(path: str | Path) -> bool:
    """Whether the FMU file carries this project's build stamp (pythonfmu entry + build hash).

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.
    """
    try:
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
    except (OSError, zipfile.BadZipFile):
        return False
    return all(s in names for s in _STAMP)


def in_process_class(resources: Path, module: str, model_identifier: str) -> type | None:
    """The slave class of an extracted FMU of ours, imported as pythonfmu imports it, or None.

    Parameters
    ----------
    resources : Path
        The extracted FMU's ``resources`` folder.
    module : str
        The pythonfmu module name (``resources/slavemodule.txt``).
    model_identifier : str
        The co-simulation model identifier: the entry module's class of that name.

    Returns
    -------
    type or None
        The class when it is an FMI 2.0 guarded slave; None otherwise (standard path).
    """
    folder = str(resources)
    if folder not in sys.path:  # pythonfmu puts the resources folder on the path too
        sys.path.insert(0, folder)
    entry = importlib.import_module(module)
    cls = getattr(entry, model_identifier, None)
    if not isinstance(cls, type) or getattr(cls, "FMI", None) != "fmi2":
        return None
    if not all(hasattr(cls, a) for a in ("_checked_step", "_get", "_set", "_get_fmu_state")):
        return None
    return cls


class InProcessFmu:
    """The subset of fmpy's ``FMU2Slave`` that :class:`~.fmu.FmuComponent` uses, served by
    calling the slave's Python methods directly.

    Parameters
    ----------
    cls : type
        The slave class (:func:`in_process_class`).
    instance_name : str
        ``fmi2Instantiate``'s instance name.
    resources : Path
        The extracted FMU's resources folder.
    receive : callable
        ``(status, category, message)`` for every message the slave logs.
    """

    in_process = True
    fmiCallLogger = None

    def __init__(self, cls: type, instance_name: str, resources: Path,
                 receive: Callable[[int, str, str], None]) -> None:
        self._receive = receive
        self._name = instance_name
        self.fatal = False
        self.component = self  # fmpy passes its handle first; here it is this object
        try:
            self.slave = cls(instance_name=instance_name, resources=str(resources),
                             visible=False)
        except Exception as exc:
            raise FMICallException(function="fmi2Instantiate", status=_FATAL) from exc
        # an FMU built before the slave had it reads its outputs as a list
        self._output_array = getattr(self.slave, "_output_array", None)
        # and makes the step's three calls one by one (GuardedSlave._exchange_ready)
        self._one_call = getattr(self.slave, "_exchange", None)
        self._drain()

    # -- the boundary -----------------------------------------------------------------
    def _drain(self) -> int:
        """Forward the slave's queued messages; the worst status among them."""
        queue = self.slave.log_queue
        worst = _OK
        if queue:
            for m in list(queue):
                status = int(m.status)
                worst = max(worst, status)
                self._receive(status, m.category or "", str(m.msg))
            queue.clear()
        return worst

    def _finish(self, function: str, status: int) -> int:
        """The shim's rule: the worst logged status wins (a logged discard is an error)."""
        worst = self._drain()
        if status == _FATAL or worst == _FATAL:
            self.fatal = True
            status = _FATAL
        elif worst > status:
            status = _ERROR if worst == _DISCARD else worst
        if status > _WARNING:
            raise FMICallException(function=function, status=status)
        return status

    def _call(self, function: str, method: Callable[..., Any], *args: Any) -> Any:
        """Call a slave method under the shim's rules; returns its result."""
        if self.fatal:
            self._receive(_FATAL, "logStatusFatal",
                          "call refused: the instance had a fatal error; free it")
            raise FMICallException(function=function, status=_FATAL)
        try:
            result = method(*args)
        except Exception as exc:  # pythonfmu: any Python exception is fatal
            self._receive(_FATAL, "logStatusFatal", f"{type(exc).__name__}: {exc}")
            self._finish(function, _FATAL)
        return result

    # -- life cycle -------------------------------------------------------------------
    def setupExperiment(self, tolerance: float | None = None, startTime: float = 0.0,
                        stopTime: float | None = None) -> int:
        """``fmi2SetupExperiment``."""
        self._call("fmi2SetupExperiment", self.slave.setup_experiment, float(startTime),
                   stopTime, tolerance)
        return self._finish("fmi2SetupExperiment", _OK)

    def enterInitializationMode(self) -> int:
        """``fmi2EnterInitializationMode``."""
        self._call("fmi2EnterInitializationMode", self.slave.enter_initialization_mode)
        return self._finish("fmi2EnterInitializationMode", _OK)

    def exitInitializationMode(self) -> int:
        """``fmi2ExitInitializationMode``."""
        self._call("fmi2ExitInitializationMode", self.slave.exit_initialization_mode)
        return self._finish("fmi2ExitInitializationMode", _OK)

    def fmi2DoStep(self, component: Any, t: float, h: float, no_set_prior: int) -> int:
        """``fmi2DoStep`` from ``t`` by ``h`` [s]: OK, or discard when the slave says False."""
        ok = self._call("fmi2DoStep", self.slave.do_step, t, h)
        return self._finish("fmi2DoStep", _OK if ok else _DISCARD)

    def fmi2CancelStep(self, component: Any) -> int:
        """Never reached: the slave steps synchronously."""
        return _OK

    def terminate(self) -> int:
        """``fmi2Terminate``."""
        self._call("fmi2Terminate", self.slave.terminate)
        return self._finish("fmi2Terminate", _OK)

    def fmi2FreeInstance(self, component: Any) -> None:
        """Drop the slave."""
        self._drain()
        self.slave = self._output_array = self._one_call = None

    def freeLibrary(self) -> None:
        """Nothing to unload."""

    def _unsupported(self, function: str, what: str) -> None:
        self._receive(_ERROR, "logStatusError", f"{function}: {what}")
        raise FMICallException(function=function, status=_ERROR)

    def getRealStatus(self, kind: int) -> float:
        """As the shim: pythonfmu's answer is not forwarded (an error)."""
        self._unsupported("fmi2GetRealStatus", "no real status")
        return 0.0

    def getBooleanStatus(self, kind: int) -> bool:
        """As the shim: no boolean status (an error)."""
        self._unsupported("fmi2GetBooleanStatus", "no boolean status")
        return False

    def fmi2SetRealInputDerivatives(self, component: Any, *args: Any) -> int:
        """Our FMUs do not declare ``canInterpolateInputs``: an error, never reached."""
        self._unsupported("fmi2SetRealInputDerivatives", "input derivatives not supported")
        return _ERROR

    # -- values -----------------------------------------------------------------------
    def _get(self, function: str, method: Callable[..., Any], vrs: list[int]) -> list[Any]:
        values = self._call(function, method, vrs)
        if self.slave.log_queue:
            self._finish(function, _OK)
        return values

    def _set(self, function: str, method: Callable[..., Any], vrs: list[int],
             values: list[Any]) -> None:
        self._call(function, method, vrs, values)
        if self.slave.log_queue:
            self._finish(function, _OK)

    def get_list(self, kind: str, vrs: list[int]) -> list[Any]:
        """The slave's values of ``vrs`` (``kind``: Real, Integer, Boolean, String)."""
        return self._get(f"fmi2Get{kind}", getattr(self.slave, f"get_{kind.lower()}"), vrs)

    def set_list(self, kind: str, vrs: list[int], values: list[Any]) -> None:
        """Set ``vrs`` to ``values`` in the slave."""
        self._set(f"fmi2Set{kind}", getattr(self.slave, f"set_{kind.lower()}"), vrs, values)

    def get_real_list(self, vrs: list[int]) -> list[float]:
        """Real values of ``vrs`` (the per-step read: its method known, not looked up)."""
        return self._get("fmi2GetReal", self.slave.get_real, vrs)

    def get_real_array(self, vrs: list[int]) -> np.ndarray:
        """Real values of ``vrs`` as a new float64 array: the model's output vector copied
        when the slave serves all its outputs as one (``GuardedSlave._output_array``, issue 14;
        the same values), else :meth:`get_real_list`'s list converted."""
        got = self._slave_vector(vrs)
        if got is not None:
            return got.copy()
        return np.array(self.get_real_list(vrs), dtype=float)

    def _slave_vector(self, vrs: list[int]) -> np.ndarray | None:
        """The slave's own output vector for ``vrs`` (``GuardedSlave._output_array``, read
        under the shim's rules), or None where it serves none: not a copy."""
        if self._output_array is None:
            return None
        return self._get("fmi2GetReal", self._output_array, vrs)

    def exchange(self, vin: list[int], values: list[float], t: float, h: float,
                 vout: list[int]) -> tuple[int, np.ndarray]:
        """:meth:`set_real_list` of the inputs, :meth:`fmi2DoStep` from ``t`` by ``h`` [s] and
        :meth:`get_real_array` of the outputs in one call (issue 14): the same slave calls
        with the same values under the same rules (the shim's), one after the other.

        Returns
        -------
        (int, ndarray)
            The step's status (OK or warning) and the outputs: the model's own vector where
            the slave serves one (not a copy: read it before the next call, never write to
            it), else a new array.

        Raises
        ------
        FMICallException
            As the three calls raise it; its ``function`` says which failed.
        """
        slave = self.slave
        if self.fatal or slave is None:  # refused as each call refuses it
            self.set_real_list(vin, values)
        one = self._one_call
        got = None
        if one is not None:  # the slave makes the three calls as one where it can
            got = self._call("fmi2DoStep", one, vin, values, t, h, vout)
        if got is None:  # the three calls, one after the other
            self.set_real_list(vin, values)
            got = self._call("fmi2DoStep", slave.do_step, t, h), None
        ok, vector = got
        # the shim's rule for the step's status, run only when it can change it
        status = (self._finish("fmi2DoStep", _OK if ok else _DISCARD)
                  if slave.log_queue or not ok else _OK)
        if vector is None:
            vector = self._slave_vector(vout)
        if vector is None:
            vector = np.array(self.get_real_list(vout), dtype=float)
        return status, vector

    def set_real_list(self, vrs: list[int], values: list[float]) -> None:
        """Set Real ``vrs`` (the per-step write: its method known, not looked up)."""
        self._set("fmi2SetReal", self.slave.set_real, vrs, values)

    def setReal(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        """fmpy's ``setReal``."""
        self.set_list("Real", [int(v) for v in vrs], [float(v) for v in values])

    def setInteger(self, vrs: Sequence[int], values: Sequence[int]) -> None:
        """fmpy's ``setInteger``."""
        self.set_list("Integer", [int(v) for v in vrs], [int(v) for v in values])

    def setBoolean(self, vrs: Sequence[int], values: Sequence[bool]) -> None:
        """fmpy's ``setBoolean`` (pythonfmu hands the slave Python bools)."""
        self.set_list("Boolean", [int(v) for v in vrs], [bool(v) for v in values])

    def setString(self, vrs: Sequence[int], values: Sequence[Any]) -> None:
        """fmpy's ``setString`` (bytes or str; the slave gets str)."""
        texts = [v.decode() if isinstance(v, bytes) else str(v) for v in values]
        self.set_list("String", [int(v) for v in vrs], texts)

    # -- FMU state --------------------------------------------------------------------
    def getFMUstate(self) -> Any:
        """``fmi2GetFMUstate``: the slave's state object is the handle."""
        state = self._call("fmi2GetFMUstate", self.slave._get_fmu_state)
        self._finish("fmi2GetFMUstate", _OK)
        return state

    def setFMUstate(self, state: Any) -> None:
        """``fmi2SetFMUstate``."""
        self._call("fmi2SetFMUstate", self.slave._set_fmu_state, state)
        self._finish("fmi2SetFMUstate", _OK)

    def freeFMUstate(self, state: Any) -> None:
        """``fmi2FreeFMUstate``: the handle is garbage collected."""
