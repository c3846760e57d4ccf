"""Master algorithms: how one macro step couples the components.

Schemes
-------
Every input is held constant over a macro step ``[t, t+h]`` (FMI 2.0 co-simulation without
input derivatives). Its value comes from the source output at the step's start ``y0 = y(t)``
and an estimate ``y1`` of the source output at ``t+h``:

* extrapolation order 0: ``u = y1``; order 1: ``u = (y0 + y1)/2``, the mean of the linear
  interpolant over the step (second-order accurate for the integral of the input);
* ``y1`` is the source's new output if the source has already stepped in this macro step
  (Gauss–Seidel: sources earlier in the order), otherwise a prediction: ``y0`` for order 0,
  ``y0 + h·(y0 − y(t−h_prev))/h_prev`` for order 1 (constant on the first step);
* iterative coupling: after the first pass every component is rolled back to ``t`` and
  stepped again with ``y1`` = the outputs of the previous pass, until the coupling outputs
  change by less than ``atol + rtol·|y|`` between passes (or ``max_iterations``).

With order 0 Jacobi and Gauss–Seidel are first-order accurate in ``h``; order 1 makes them
second order (the tests measure both on a split two-mass oscillator).

Only Real signals are extrapolated and averaged; Integer, Boolean, Enumeration and String
signals are piecewise constant by nature and always take ``y1`` as it is known.

Input derivatives: with order 1, a component that can interpolate its inputs (FMI
``canInterpolateInputs``) gets the linear interpolant itself instead of its mean: the
value ``y0`` at ``t`` and the slope ``(y1 − y0)/h`` (``fmi2SetRealInputDerivatives``).

After the pass, components with direct-feedthrough outputs are refreshed in dependency order
with their inputs at ``t+h`` so every output at a communication point is consistent.

Step-size control
-----------------
The error estimate of a macro step is the largest coupling defect, the difference between
the predicted and the actual source output at ``t+h``, scaled by ``atol + rtol·|y|``. The
defect of an order-p prediction is O(h^(p+1)), so the next step is
``h·safety·err^(−1/(p+1))`` (clipped to the growth limits, rounded down to whole ticks,
within ``[min_step, max_step]``). A step with ``err > 1`` is rejected and redone from a
rollback; at the minimum step it is accepted and counted.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..components.base import Component
from ..components.driver import EventTrack
from ..errors import CosimError
from .wiring import Wiring

#: The fixed-step pass without extrapolation or iteration calls each component once a macro
#: step (:meth:`~cosim.components.base.Component.exchange`) and once in the refresh
#: (:meth:`~cosim.components.base.Component.outputs_for`), over per-run plans of bound calls
#: and index arrays (issue 14: the per-macro-step cost of the chain). Components give the same
#: values either way; off: set_inputs, do_step and get_outputs, as every other pass calls them.
ONE_CALL = True


class AlgorithmError(CosimError, ValueError):
    """The master algorithm is configured with impossible values."""


def _positive(where: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
        math.isfinite(value) and value > 0
    ):
        raise AlgorithmError(f"{where}: expected a finite number > 0, got {value!r}")


@dataclass(frozen=True)
class Iteration:
    """Iterative coupling (waveform relaxation with rollback) within each macro step.

    Parameters
    ----------
    max_iterations : int
        Most passes per macro step (the first pass included), >= 2.
    rtol, atol : float
        Convergence when every coupling output changes by <= ``atol + rtol·|y|`` between two
        passes (``atol`` in the output's SI unit).
    """

    max_iterations: int = 10
    rtol: float = 1e-8
    atol: float = 1e-10

    def __post_init__(self) -> None:
        if isinstance(self.max_iterations, bool) or not isinstance(self.max_iterations, int) \
                or self.max_iterations < 2:
            raise AlgorithmError(
                f"iteration.max_iterations: expected an integer >= 2, got {self.max_iterations!r}"
            )
        _positive("iteration.rtol", self.rtol)
        _positive("iteration.atol", self.atol)


@dataclass(frozen=True)
class AdaptiveStep:
    """Adaptive macro step from the coupling-defect error estimate.

    Parameters
    ----------
    min_step, max_step : float
        Bounds of the macro step [s]; ``min_step`` is also the tick of the time grid unless
        ``tick`` is given, so every step is a whole number of ticks.
    rtol, atol : float
        Tolerance on the coupling defect (``atol`` in the output's SI unit).
    safety : float
        Factor < 1 on the optimal step.
    max_growth, max_shrink : float
        Limits of the step ratio between two steps (> 1 each: grow at most ``max_growth``
        times, shrink at most ``max_shrink`` times).
    tick : float, optional
        Grid spacing [s] (must divide into ``min_step``).
    """

    min_step: float
    max_step: float
    rtol: float = 1e-4
    atol: float = 1e-8
    safety: float = 0.9
    max_growth: float = 2.0
    max_shrink: float = 5.0
    tick: float | None = None

    def __post_init__(self) -> None:
        for name in ("min_step", "max_step", "rtol", "atol", "safety"):
            _positive(f"adaptive.{name}", getattr(self, name))
        if self.max_step < self.min_step:
            raise AlgorithmError(
                f"adaptive: max_step {self.max_step} s is below min_step {self.min_step} s"
            )
        if self.safety >= 1:
            raise AlgorithmError(f"adaptive.safety: expected < 1, got {self.safety}")
        for name in ("max_growth", "max_shrink"):
            _positive(f"adaptive.{name}", getattr(self, name))
            if getattr(self, name) <= 1:
                raise AlgorithmError(f"adaptive.{name}: expected > 1, got {getattr(self, name)}")
        if self.tick is not None:
            _positive("adaptive.tick", self.tick)
            if self.tick > self.min_step * (1 + 1e-12):
                raise AlgorithmError(
                    f"adaptive.tick {self.tick} s is larger than min_step {self.min_step} s"
                )

    @property
    def grid(self) -> float:
        """Tick of the time grid [s]."""
        return self.tick if self.tick is not None else self.min_step


@dataclass(frozen=True)
class Algorithm:
    """How the master couples the components.

    Parameters
    ----------
    step : float
        Macro step [s] (the first step when adaptive).
    scheme : {"jacobi", "gauss-seidel"}
        Jacobi steps every component from the same inputs; Gauss–Seidel steps them one after
        another in ``order``, each using the new outputs of those before it.
    order : sequence of str, optional
        Gauss–Seidel order by component name (all components, each once); the order in which
        the components were given by default.
    extrapolation : {0, 1}
        Order of the input extrapolation (0: hold; 1: linear, see the module docstring).
    iteration : Iteration, optional
        Iterate each macro step to convergence (needs save/restore on every component).
    adaptive : AdaptiveStep, optional
        Adapt the macro step (needs save/restore on every component).
    input_derivatives : bool
        With extrapolation 1, give components that can interpolate their inputs the slope
        of each Real input (``fmi2SetRealInputDerivatives``) instead of its mean.
    """

    step: float
    scheme: Literal["jacobi", "gauss-seidel"] = "jacobi"
    order: tuple[str, ...] | None = None
    extrapolation: int = 0
    iteration: Iteration | None = None
    adaptive: AdaptiveStep | None = None
    input_derivatives: bool = True

    def __post_init__(self) -> None:
        _positive("step", self.step)
        if self.scheme not in ("jacobi", "gauss-seidel"):
            raise AlgorithmError(
                f"scheme: expected 'jacobi' or 'gauss-seidel', got {self.scheme!r}"
            )
        if self.extrapolation not in (0, 1) or isinstance(self.extrapolation, bool):
            raise AlgorithmError(f"extrapolation: expected 0 or 1, got {self.extrapolation!r}")
        if self.order is not None:
            object.__setattr__(self, "order", tuple(self.order))
        if self.adaptive is not None and not (
            self.adaptive.min_step <= self.step <= self.adaptive.max_step
        ):
            raise AlgorithmError(
                f"step {self.step} s is outside the adaptive range "
                f"[{self.adaptive.min_step}, {self.adaptive.max_step}] s"
            )

    @property
    def needs_rollback(self) -> bool:
        """Whether components must save and restore their state."""
        return self.iteration is not None or self.adaptive is not None


@dataclass
class StepOutcome:
    """What one macro step produced."""

    outputs: np.ndarray  #: global output vector at t+h
    error: float  #: scaled coupling defect (<= 1 within tolerance); 0 without adaptivity
    iterations: int  #: passes made
    converged: bool  #: iteration converged (True without iteration)
    order: int = 0  #: extrapolation order actually used (0 on the first step: no history)


class MacroStepper:
    """Executes macro steps of a configured algorithm over a checked wiring.

    Parameters
    ----------
    wiring : Wiring
        Checked connections and array layout.
    algorithm : Algorithm
        The coupling configuration.
    overrides : list of list of (int, EventTrack)
        Per component: input index and the event track that overrides it.
    """

    def __init__(
        self,
        wiring: Wiring,
        algorithm: Algorithm,
        overrides: Sequence[Sequence[tuple[int, EventTrack]]] | None = None,
    ) -> None:
        self.wiring, self.algorithm = wiring, algorithm
        comps = wiring.components
        self.components: tuple[Component, ...] = comps
        names = [c.name for c in comps]
        if algorithm.order is None:
            order = list(range(len(comps)))
        else:
            unknown = [n for n in algorithm.order if n not in names]
            if unknown or sorted(algorithm.order) != sorted(names):
                raise AlgorithmError(
                    f"order {list(algorithm.order)}: must name every component exactly once "
                    f"(components: {names}{'; unknown: ' + str(unknown) if unknown else ''})"
                )
            order = [names.index(n) for n in algorithm.order]
        self.order = order
        if algorithm.needs_rollback:
            cannot = [c.name for c in comps if not c.can_save_state]
            if cannot:
                raise AlgorithmError(
                    "iterative coupling and adaptive steps roll back, but these components "
                    f"cannot save their state: {', '.join(cannot)}"
                )
        if algorithm.adaptive is not None:
            fixed = [c.name for c in comps if not c.can_vary_step]
            if fixed:
                raise AlgorithmError(
                    "adaptive steps vary the macro step, but these components only accept a "
                    f"fixed step: {', '.join(fixed)}"
                )
        self.overrides = [list(o) for o in (overrides or [[] for _ in comps])]
        self.slices = [
            slice(off, off + len(c.outputs)) for off, c in zip(wiring.output_offset, comps,
                                                                strict=True)
        ]
        self._clock = [0.0] * len(comps)
        #: Times every component was rolled back to a saved state (iteration, rejection).
        self.rollbacks = 0
        self._coupling = wiring.coupling_slots
        self._continuous = np.flatnonzero(wiring.continuous)
        self.gauss_seidel = algorithm.scheme == "gauss-seidel"
        #: One pass per step with the inputs held: :meth:`step` takes the short way.
        self._plain = (algorithm.extrapolation != 1 and algorithm.iteration is None
                       and algorithm.adaptive is None)
        #: Per component in stepping order: index, component, input sources, output slice,
        #: event overrides (precomputed so the step loop does no lookups).
        self._plan = [
            (ci, comps[ci], wiring.source_index[ci], self.slices[ci], self.overrides[ci],
             wiring.continuous[wiring.source_index[ci]],
             algorithm.extrapolation == 1 and algorithm.input_derivatives
             and comps[ci].can_interpolate_inputs)
            for ci in order
        ]

    @property
    def plain(self) -> bool:
        """Whether a step is one pass with the inputs held (no extrapolation, iteration or
        adaptive step): :meth:`plain_step` may take it."""
        return self._plain

    def prepare(self) -> None:
        """Bind the calls of :meth:`plain_step` (at the start of a run: a component's methods
        as they are then)."""
        comps, slices, src = self.components, self.slices, self.wiring.source_index
        self._one_call = tuple((ci, comps[ci].exchange, src[ci], slices[ci],
                                tuple(self.overrides[ci])) for ci in self.order)
        self._refresh_calls = tuple((ci, comps[ci].outputs_for, src[ci], slices[ci],
                                     tuple(self.overrides[ci]))
                                    for ci in self.wiring.propagation)

    def plain_step(self, t: float, h: float, y0: np.ndarray) -> np.ndarray:
        """One macro step of a plain algorithm (:attr:`plain`) from ``t`` [s] by ``h`` [s]:
        the pass and the refresh of :meth:`step`, one call per component each
        (:data:`ONE_CALL`; :meth:`prepare` first). The same values as :meth:`step`'s.

        Returns
        -------
        ndarray
            The new global vector at ``t + h`` (outputs and held constants).
        """
        new = y0.copy()
        source = new if self.gauss_seidel else y0
        clock, perf = self._clock, time.perf_counter
        for ci, exchange, idx, sl, overrides in self._one_call:
            u = source[idx]
            for k, track in overrides:
                u[k] = track.value(t, u[k])
            c0 = perf()
            new[sl] = exchange(t, h, u)
            clock[ci] += perf() - c0
        t_end = t + h
        for ci, outputs_for, idx, sl, overrides in self._refresh_calls:
            u = new[idx]
            for k, track in overrides:
                u[k] = track.value(t_end, u[k])
            c0 = perf()
            new[sl] = outputs_for(u)
            clock[ci] += perf() - c0
        return new

    # -- state -----------------------------------------------------------------------
    def save(self) -> list[object]:
        """Snapshot of every component."""
        return [c.save_state() for c in self.components]

    def restore(self, states: Sequence[object]) -> None:
        """Roll every component back to a snapshot (counted in :attr:`rollbacks`)."""
        self.rollbacks += 1
        for c, s in zip(self.components, states, strict=True):
            c.restore_state(s)

    def discard(self, states: Sequence[object]) -> None:
        """Release a snapshot."""
        for c, s in zip(self.components, states, strict=True):
            c.discard_state(s)

    # -- inputs ----------------------------------------------------------------------
    def inputs_at(self, ci: int, values: np.ndarray, t_eval: float) -> np.ndarray:
        """Gathered inputs of component ``ci`` from a global vector, events applied."""
        u = values[self.wiring.source_index[ci]]
        for k, track in self.overrides[ci]:
            u[k] = track.value(t_eval, u[k])
        return u

    def refresh(self, values: np.ndarray, t: float) -> None:
        """Update direct-feedthrough outputs in ``values`` for the inputs at time ``t``."""
        clock, perf = self._clock, time.perf_counter
        for ci in self.wiring.propagation:
            u = self.inputs_at(ci, values, t)
            comp = self.components[ci]
            t0 = perf()
            comp.set_inputs(u)
            values[self.slices[ci]] = comp.get_outputs()
            clock[ci] += perf() - t0

    @property
    def component_time(self) -> list[float]:
        """Wall time spent in each component's calls since the last reset [s]."""
        return self._clock

    def reset_clock(self) -> None:
        """Zero the per-component wall times."""
        self._clock = [0.0] * len(self.components)

    # -- the macro step ----------------------------------------------------------------
    def step(
        self,
        t: float,
        h: float,
        y0: np.ndarray,
        y_prev: np.ndarray | None,
        h_prev: float,
        states: Sequence[object] | None,
    ) -> StepOutcome:
        """One macro step from ``t`` by ``h``.

        Parameters
        ----------
        t, h : float
            Start [s] and size [s] of the step.
        y0 : ndarray
            Global vector at ``t`` (outputs and held constants).
        y_prev : ndarray or None
            Global vector at the previous communication point (None on the first step).
        h_prev : float
            Size of the previous step [s].
        states : sequence or None
            Snapshot at ``t`` (required for iteration).
        """
        alg = self.algorithm
        if self._plain:  # one pass, inputs held: the common case, without the general path's
            new = self._pass(t, h, t, y0, y0)  # prediction, iteration and error estimate
            self.refresh(new, t + h)
            return StepOutcome(outputs=new, error=0.0, iterations=1, converged=True, order=0)
        order = 1 if alg.extrapolation == 1 and y_prev is not None else 0
        # ``guess``: every source's output at t+h as far as known before stepping (a
        # prediction, then the previous pass when iterating); never written to.
        if order == 1:
            assert y_prev is not None
            guess, c = y0.copy(), self._continuous
            guess[c] += (y0[c] - y_prev[c]) * (h / h_prev)
        else:
            guess = y0
        t_in = t + 0.5 * h if alg.extrapolation == 1 else t
        passes = 1 if alg.iteration is None else alg.iteration.max_iterations
        converged = alg.iteration is None
        coupling = self._coupling
        for it in range(passes):
            if it > 0:
                assert states is not None
                self.restore(states)
            new = self._pass(t, h, t_in, y0, guess)
            if alg.iteration is None:
                break
            change = np.abs(new[coupling] - guess[coupling])
            scale = alg.iteration.atol + alg.iteration.rtol * np.abs(new[coupling])
            if it > 0 and np.all(change <= scale):
                converged = True
                break
            guess = new
        self.refresh(new, t + h)
        return StepOutcome(
            outputs=new,
            error=0.0 if alg.adaptive is None else self._error(new, y0, y_prev, order, h,
                                                               h_prev),
            iterations=it + 1,
            converged=converged,
            order=order,
        )

    def _pass(self, t: float, h: float, t_in: float, y0: np.ndarray,
              guess: np.ndarray) -> np.ndarray:
        """Step every component once; return the new global vector."""
        # Gauss–Seidel reads from the vector being filled, so sources already stepped give
        # their new output and the others their guess; Jacobi reads the guess only.
        new = guess.copy()
        source = new if self.gauss_seidel else guess
        order1 = self.algorithm.extrapolation == 1
        clock = self._clock
        perf = time.perf_counter
        for ci, comp, idx, sl, overrides, real, derivatives in self._plan:
            u = source[idx]
            if derivatives:  # the line through y0 at t and y1 at t+h, given as value + slope
                du = np.where(real, (u - y0[idx]) / h, 0.0)
                u[real] = y0[idx][real]
            elif order1:  # its mean over the step
                u[real] = 0.5 * (y0[idx][real] + u[real])
            for k, track in overrides:
                u[k] = track.value(t_in, u[k])
                if derivatives:
                    du[k] = 0.0
            t0 = perf()
            comp.set_inputs(u)
            if derivatives:
                comp.set_input_derivatives(du)
            comp.do_step(t, h)
            new[sl] = comp.get_outputs()
            clock[ci] += perf() - t0
        return new

    def _error(self, new: np.ndarray, y0: np.ndarray, y_prev: np.ndarray | None, order: int,
               h: float, h_prev: float) -> float:
        """Scaled coupling defect: predicted against actual source outputs at t+h."""
        adaptive = self.algorithm.adaptive
        c = self.wiring.continuous_coupling  # a discrete signal's jump is no defect
        if adaptive is None or c.size == 0:
            return 0.0
        if order == 1 and y_prev is not None:
            p = y0[c] + (y0[c] - y_prev[c]) * (h / h_prev)
        else:
            p = y0[c]
        y = new[c]
        scale = adaptive.atol + adaptive.rtol * np.maximum(np.abs(p), np.abs(y))
        return float(np.max(np.abs(y - p) / scale))


class StepSizeController:
    """Chooses the next macro step (in ticks) from the error estimate.

    Parameters
    ----------
    adaptive : AdaptiveStep
        Bounds, tolerances and growth limits.
    tick : float
        Grid tick [s].
    """

    def __init__(self, adaptive: AdaptiveStep, tick: float) -> None:
        self.a = adaptive
        self.tick = tick
        self.min_ticks = max(1, math.floor(adaptive.min_step / tick + 1e-9))
        self.max_ticks = max(self.min_ticks, math.floor(adaptive.max_step / tick + 1e-9))

    def clamp(self, ticks: float) -> int:
        """Whole ticks within the bounds."""
        return int(min(self.max_ticks, max(self.min_ticks, math.floor(ticks + 1e-9))))

    def next_ticks(self, ticks: int, error: float, order: int, just_rejected: bool) -> int:
        """Step after an accepted step of ``ticks`` with ``error`` (no growth after a reject).

        ``order`` is the extrapolation order p used; the defect scales as h^(p+1).
        """
        exponent = 1.0 / (order + 1)
        factor = self.a.max_growth if error == 0 else self.a.safety * error ** -exponent
        factor = min(self.a.max_growth, max(1.0 / self.a.max_shrink, factor))
        if just_rejected:
            factor = min(factor, 1.0)
        return self.clamp(ticks * factor)

    def retry_ticks(self, ticks: int, error: float, order: int) -> int:
        """Smaller step after a rejected step."""
        factor = self.a.safety * error ** -(1.0 / (order + 1))
        factor = min(0.9, max(1.0 / self.a.max_shrink, factor))
        return min(ticks - 1, self.clamp(ticks * factor)) if ticks > self.min_ticks else ticks
