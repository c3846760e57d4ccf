"""Any python-control ``NonlinearIOSystem`` as a component, over ``IOSystemStepper``.

The stepper integrates the system inside each macro step with a solver suited to it
(discrete-time systems: their own update on the integer sample grid; continuous ones: RK4
sub-steps no longer than ``max_internal_step``), the input held over the step.

python-control systems carry neither units nor a system-level direct-feedthrough
declaration. Units are given by the caller (``units``; a port without one is reported by the
wiring as undeclared). Feedthrough, unless given (``feedthrough``) or declared by a single
block (``sys.feedthrough``), is measured: every input is perturbed at several operating
points and an output that moves depends on it directly. A dependence hidden at every probe
(e.g. behind a saturation active at all of them) would be missed; give ``feedthrough``
explicitly where that matters.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from control.nlsys import NonlinearIOSystem

from powertrain.errors import PowertrainError
from powertrain.stepper import IOSystemStepper

from ..errors import StepError, WiringError
from .base import Causality, Component, PortSpec

#: A discrete-time power train of built-in blocks is stepped through its numba pass
#: (:meth:`powertrain.schedule.InterconnectSchedule.compile_numba`: the same results bit for
#: bit, issue 14); off: the Python pass (the chain benchmark compares both).
COMPILED_PASS = True

#: Input values at which feedthrough is probed (besides the start values).
_PROBE_POINTS = (0.0, 1.0, -1.0, 10.0, 100.0)


class IOSystemComponent(Component):
    """A ``control.NonlinearIOSystem`` stepped by the master.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        The system (continuous or discrete-time).
    name : str, optional
        Component name; the system's name by default.
    x0 : array_like, optional
        Initial state (default: ``sys.initial_state`` or zeros).
    params : mapping, optional
        python-control parameters of the system.
    max_internal_step : float, optional
        Longest RK4 sub-step for continuous systems [s].
    units : mapping of str to str, optional
        SI unit of each input/output by name.
    feedthrough : mapping of str to sequence of str, optional
        Per output, the inputs it depends on directly (outputs not listed: none). Measured
        when not given.
    input_start : mapping of str to float, optional
        Input values before the first ``set_inputs`` (default 0), also the probe point.
    compiled : bool, optional
        Step through the compiled pass where the system has one (default
        :data:`COMPILED_PASS`).
    """

    def __init__(
        self,
        sys: NonlinearIOSystem,
        name: str | None = None,
        x0: Any = None,
        params: Mapping[str, Any] | None = None,
        max_internal_step: float | None = None,
        units: Mapping[str, str] | None = None,
        feedthrough: Mapping[str, Sequence[str]] | None = None,
        input_start: Mapping[str, float] | None = None,
        compiled: bool | None = None,
    ) -> None:
        self.stepper = IOSystemStepper(sys, x0=x0, params=params,
                                       max_internal_step=max_internal_step,
                                       compiled=COMPILED_PASS if compiled is None else compiled)
        super().__init__(name or self.stepper.name)
        units = dict(units or {})
        ins, outs = self.stepper.input_names, self.stepper.output_names
        unknown = sorted(set(units) - set(ins) - set(outs))
        if unknown:
            raise WiringError(f"{self.name}: units given for unknown ports {unknown}")
        start = dict(input_start or {})
        bad = sorted(set(start) - set(ins))
        if bad:
            raise WiringError(f"{self.name}: input_start names unknown inputs {bad}")
        self._u0 = np.array([float(start.get(n, 0.0)) for n in ins])
        self._x0 = self.stepper.state
        deps = self._feedthrough(sys, feedthrough)
        ports = [PortSpec(n, Causality.INPUT, units.get(n, ""), start=float(self._u0[i]))
                 for i, n in enumerate(ins)]
        ports += [PortSpec(n, Causality.OUTPUT, units.get(n, ""), depends_on=deps[n])
                  for n in outs]
        self._set_ports(ports)
        self._t = 0.0
        self._u = self._u0.copy()

    def _feedthrough(
        self, sys: NonlinearIOSystem, given: Mapping[str, Sequence[str]] | None
    ) -> dict[str, tuple[str, ...]]:
        ins, outs = self.stepper.input_names, self.stepper.output_names
        declared = given if given is not None else getattr(sys, "feedthrough", None)
        if declared is not None:
            bad = [(o, i) for o, ii in declared.items() for i in ii
                   if o not in outs or i not in ins]
            if bad:
                raise WiringError(f"{self.name}: feedthrough names unknown ports {bad}")
            return {o: tuple(declared.get(o, ())) for o in outs}
        return self._measure_feedthrough()

    def _measure_feedthrough(self) -> dict[str, tuple[str, ...]]:
        ins, outs = self.stepper.input_names, self.stepper.output_names
        found: dict[str, set[str]] = {o: set() for o in outs}
        points = [self._u0] + [np.full(len(ins), v) for v in _PROBE_POINTS]
        for base in points:
            try:
                y0 = self.stepper.outputs(0.0, base)
            except PowertrainError:
                continue  # an operating point the system refuses tells nothing
            for i, name in enumerate(ins):
                for delta in (1e-3 * (1.0 + abs(base[i])), -1e-3 * (1.0 + abs(base[i]))):
                    u = base.copy()
                    u[i] += delta
                    try:
                        y = self.stepper.outputs(0.0, u)
                    except PowertrainError:
                        continue
                    moved = np.abs(y - y0) > 1e-12 * (1.0 + np.abs(y0))
                    for k in np.flatnonzero(moved):
                        found[outs[k]].add(name)
        self.stepper.state = self._x0
        return {o: tuple(n for n in ins if n in found[o]) for o in outs}

    @property
    def can_save_state(self) -> bool:
        """The state is a vector: always savable."""
        return True

    def initialise(self, t0: float) -> None:
        """Reset to the initial state at ``t0``."""
        self.stepper.state = self._x0
        self._t = float(t0)
        self._u = self._u0.copy()

    def set_inputs(self, values: np.ndarray) -> None:
        """Inputs in :attr:`inputs` order, held over the next step."""
        self._u = values

    def do_step(self, t: float, h: float) -> None:
        """Advance the system from ``t`` by ``h``."""
        try:
            self.stepper.advance(t, h, self._u)
        except PowertrainError as exc:
            raise StepError(getattr(exc, "time", t), self.name, str(exc)) from exc
        self._t = t + h

    def get_outputs(self) -> np.ndarray:
        """Outputs at the current time, state and inputs."""
        try:
            return self.stepper.outputs(self._t, self._u)
        except PowertrainError as exc:
            raise StepError(self._t, self.name, str(exc)) from exc

    def exchange(self, t: float, h: float, inputs: np.ndarray) -> np.ndarray:
        """:meth:`set_inputs`, :meth:`do_step`, :meth:`get_outputs` in one call: through the
        stepper's compiled array pass where it has one
        (:meth:`~powertrain.stepper.IOSystemStepper.exchange`, the same values bit for bit),
        else (and for every error, which the three calls then name) the three calls."""
        y = self.stepper.exchange(t, h, inputs)
        if y is None:
            return super().exchange(t, h, inputs)
        self._u = inputs
        self._t = t + h
        return y

    def outputs_for(self, inputs: np.ndarray) -> np.ndarray:
        """:meth:`set_inputs` and :meth:`get_outputs` in one call, as :meth:`exchange`."""
        y = self.stepper.outputs_into(self._t, inputs)
        if y is None:
            return super().outputs_for(inputs)
        self._u = inputs
        return y

    def save_state(self) -> object:
        """Time, state vector and inputs."""
        return (self._t, self.stepper.state, np.array(self._u, copy=True))

    def restore_state(self, state: object) -> None:
        """Back to a saved state."""
        t, x, u = state  # type: ignore[misc]
        self.stepper.state = x
        self._t, self._u = t, np.array(u, copy=True)
