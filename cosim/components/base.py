"""The one protocol every component the master steps honours.

A component has named ports (inputs, outputs, parameters), each with an SI unit. The master
talks to it in arrays ordered as its :attr:`Component.inputs` and :attr:`Component.outputs`
tuples, so no per-step dictionary is built in the hot loop. The life cycle is::

    set_parameter(...)*  ->  initialise(t0)  ->  [set_inputs, do_step, get_outputs]*  ->  terminate

A fixed-step master may call :meth:`Component.exchange` (the three calls of a step in one)
and :meth:`Component.outputs_for` (set inputs, get outputs) instead; by default they are
those calls, and a component that serves them faster gives the same values.

``save_state`` / ``restore_state`` are available where :attr:`Component.can_save_state` is
true (needed for iterative coupling and adaptive steps, which roll back).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from ..errors import StepError, WiringError


class Causality(StrEnum):
    """What a port is for."""

    INPUT = "input"
    OUTPUT = "output"
    PARAMETER = "parameter"


@dataclass(frozen=True)
class PortSpec:
    """One port of a component.

    Parameters
    ----------
    name : str
        Port name, unique within its component (the wiring matches inputs to outputs by it).
    causality : Causality
        Input, output or parameter.
    unit : str
        SI unit symbol as the model declares it ("1" or "" for dimensionless).
    depends_on : tuple of str or None
        Outputs only: the inputs this output depends on *directly* (without a step in
        between). ``()`` = none (a state-based output); ``None`` = unknown, taken as all
        inputs (the FMI 2.0 rule when a model does not say).
    start : float or str or bool or None
        Start value as declared by the model, if any.
    type : str
        "Real", "Integer", "Boolean", "String" or "Enumeration" (an Integer with a declared
        type).
    declared_type : str
        The model's declared type name (an Enumeration's type, a Real's unit type); "" if
        none.
    tunable : bool
        Parameters only: may change during the run (events may only target tunable ones).
    description : str
        Free text from the model.
    """

    name: str
    causality: Causality
    unit: str = ""
    depends_on: tuple[str, ...] | None = ()
    start: float | int | bool | str | None = None
    type: str = "Real"
    tunable: bool = False
    description: str = ""
    declared_type: str = ""

    @property
    def continuous(self) -> bool:
        """Whether the value varies continuously (a Real): only these are extrapolated."""
        return self.type == "Real"


#: FMI 2.0 variable types a port may have.
PORT_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")


class StringTable:
    """Strings as exact float codes, so String ports travel in the master's value vector.

    Every distinct text gets one code (0, 1, 2, ... as a float, exact in float64); a code is
    never extrapolated or averaged, only copied (see :attr:`PortSpec.continuous`). The table
    is process-wide so that codes mean the same thing in every component of a run.
    """

    def __init__(self) -> None:
        self._code: dict[str, float] = {}
        self._text: list[str] = []

    def code(self, text: str) -> float:
        """The code of ``text`` (assigned on first sight)."""
        found = self._code.get(text)
        if found is None:
            found = float(len(self._text))
            self._code[text] = found
            self._text.append(text)
        return found

    def text(self, code: float) -> str:
        """The text of a code given by :meth:`code`."""
        return self._text[int(code)]


#: The one string table of the process.
STRINGS = StringTable()


class StepDiscarded(StepError):
    """A component could not complete a step but is intact (FMI ``fmi2Discard``).

    A master that can roll back may retry the step from a saved state with a smaller step.
    """


class ComponentTerminated(StepError):
    """A component ended the simulation on its own (``fmi2Discard`` + ``fmi2Terminated``).

    FMI 2.0 makes this a normal end: the run stops at the component's last successful time
    ``time``, its results complete.
    """


def normalise_unit(unit: str | None) -> str:
    """Canonical spelling of a unit symbol for comparisons.

    An undeclared unit stays "" (unknown, accepted against anything and reported by the
    wiring); dimensionless ("1", "-") maps to "1"; ``N.m``, ``N*m``, ``N·m`` and ``N m`` all
    map to ``N.m``; ``m/s2`` and ``m/s^2`` to ``m/s2``.

    Parameters
    ----------
    unit : str or None
        Unit symbol as declared.
    """
    u = (unit or "").strip()
    if not u:
        return ""
    if u in ("1", "-"):
        return "1"
    for sep in ("·", "*", " "):
        u = u.replace(sep, ".")
    return u.replace("^", "")


class Component(ABC):
    """Base of everything the master steps.

    Subclasses call ``_set_ports`` (all ports, any order) in their constructor; the derived
    ``inputs`` / ``outputs`` / ``parameters`` tuples fix the array order of
    :meth:`set_inputs` and :meth:`get_outputs`.

    Parameters
    ----------
    name : str
        Instance name, unique within a run (``vehicle``, ``powertrain``, ``driver``, ...).
    """

    def __init__(self, name: str) -> None:
        if not isinstance(name, str) or not name or "." in name:
            raise WiringError(f"component name {name!r}: expected a non-empty name without '.'")
        self.name = name
        self._set_ports(())

    # -- port tables ---------------------------------------------------------------------
    def _set_ports(self, ports: Sequence[PortSpec]) -> None:
        names = [p.name for p in ports]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise WiringError(f"component '{self.name}': duplicate port names {dup}")
        self.ports: tuple[PortSpec, ...] = tuple(ports)
        self._by_name = {p.name: p for p in self.ports}
        #: Input ports in the order of :meth:`set_inputs`.
        self.inputs = tuple(p for p in self.ports if p.causality is Causality.INPUT)
        #: Output ports in the order of :meth:`get_outputs`.
        self.outputs = tuple(p for p in self.ports if p.causality is Causality.OUTPUT)
        #: Parameters (set by name with :meth:`set_parameter`).
        self.parameters = tuple(p for p in self.ports if p.causality is Causality.PARAMETER)

    def port(self, name: str) -> PortSpec:
        """The port called ``name``; :class:`WiringError` naming the component if none."""
        try:
            return self._by_name[name]
        except (KeyError, AttributeError):
            raise WiringError(
                f"component '{self.name}' has no port '{name}' "
                f"(ports: {', '.join(p.name for p in self.ports) or 'none'})"
            ) from None

    # -- life cycle ----------------------------------------------------------------------
    @property
    def can_save_state(self) -> bool:
        """Whether :meth:`save_state` / :meth:`restore_state` work (rollback possible)."""
        return False

    @property
    def can_vary_step(self) -> bool:
        """Whether the component accepts macro steps of different sizes."""
        return True

    @property
    def can_interpolate_inputs(self) -> bool:
        """Whether :meth:`set_input_derivatives` works (FMI ``canInterpolateInputs``)."""
        return False

    def set_input_derivatives(self, derivatives: np.ndarray) -> None:
        """First time derivatives of the inputs over the next step, in :attr:`inputs` order.

        Only called when :attr:`can_interpolate_inputs` is true, after :meth:`set_inputs`;
        the input then varies as ``u + (τ − t)·du/dt`` over the step.
        """
        raise NotImplementedError(f"component '{self.name}' cannot interpolate inputs")

    def set_parameter(self, name: str, value: Any) -> None:
        """Set a parameter by name (before :meth:`initialise`, or later if tunable).

        Parameters
        ----------
        name : str
            Parameter name.
        value : float, int, bool or str
            New value, of the parameter's declared type.
        """
        raise WiringError(f"component '{self.name}' has no settable parameter '{name}'")

    def parameter_value(self, name: str) -> Any:
        """Current value of a parameter (the model's start value unless set since)."""
        return self.port(name).start

    @abstractmethod
    def initialise(self, t0: float) -> None:
        """Prepare the run at start time ``t0`` [s]; outputs are valid afterwards."""

    @abstractmethod
    def set_inputs(self, values: np.ndarray) -> None:
        """Set all inputs, in :attr:`inputs` order, SI units; held over the next step."""

    @abstractmethod
    def do_step(self, t: float, h: float) -> None:
        """Advance from time ``t`` [s] by ``h`` [s] > 0; raise ``StepError`` on failure."""

    @abstractmethod
    def get_outputs(self) -> np.ndarray:
        """All outputs, in :attr:`outputs` order, SI units, at the current time."""

    def exchange(self, t: float, h: float, inputs: np.ndarray) -> np.ndarray:
        """One macro step in one call: :meth:`set_inputs`, :meth:`do_step` from ``t`` [s] by
        ``h`` [s], :meth:`get_outputs` (what the master's fixed-step pass calls, issue 14).

        A component may serve it faster (fewer Python calls and checks a step), with the
        same values and the same errors as the three calls; this default is the three calls.

        Parameters
        ----------
        t, h : float
            Start [s] and size [s] > 0 of the step.
        inputs : ndarray
            All inputs, in :attr:`inputs` order, SI units, held over the step (the caller
            does not use the array again).

        Returns
        -------
        ndarray
            All outputs at ``t + h``, in :attr:`outputs` order. It may be the component's
            own array: read it before the next call to the component, never write to it.
        """
        self.set_inputs(inputs)
        self.do_step(t, h)
        return self.get_outputs()

    def outputs_for(self, inputs: np.ndarray) -> np.ndarray:
        """New inputs at the current time and the outputs they give: :meth:`set_inputs`,
        then :meth:`get_outputs` (the master's refresh of direct-feedthrough outputs at a
        communication point). Served faster where a component can, with the same values;
        the result as :meth:`exchange`'s.

        Parameters
        ----------
        inputs : ndarray
            All inputs, in :attr:`inputs` order, SI units.
        """
        self.set_inputs(inputs)
        return self.get_outputs()

    def save_state(self) -> object:
        """Snapshot of the complete state, for :meth:`restore_state`."""
        raise NotImplementedError(f"component '{self.name}' cannot save its state")

    def restore_state(self, state: object) -> None:
        """Go back to a snapshot taken by :meth:`save_state` (which stays valid)."""
        raise NotImplementedError(f"component '{self.name}' cannot restore its state")

    def discard_state(self, state: object) -> None:  # noqa: B027 - optional hook
        """Release a snapshot that will not be used again (frees FMU memory)."""

    def terminate(self) -> None:  # noqa: B027 - optional hook
        """End the run and free every resource; safe to call twice."""
