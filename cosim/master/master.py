"""The master: steps any set of components over checked wiring, feeds the observers.

``Master(components, connections, algorithm, observers).run(t_stop)`` returns a
:class:`RunResult` in every case once the run has started: completed, interrupted (Ctrl-C)
or failed (a component raised). The result says which, when it stopped, and what it cost;
observers are finished and components terminated in every case, so results streamed to
disk are complete up to the last accepted step. Wiring and configuration errors are raised
from the constructor, before anything runs.

Ctrl-C: while running in the main thread the master catches SIGINT itself and stops after
the current macro step (a second Ctrl-C interrupts at once, as usual). This keeps the
signal from landing inside an FMU's Python code, where it would surface as an FMU error.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..components.base import Causality, Component, ComponentTerminated, StepDiscarded
from ..components.driver import Event, EventTrack
from ..errors import CosimError, StepError, WiringError
from . import algorithms
from .algorithms import Algorithm, MacroStepper, StepSizeController
from .clock import Clock
from .observers import Observer
from .result import RunResult
from .wiring import Connection, Wiring

_sum = np.add.reduce  # ndarray.sum without its Python wrapper (a call per macro step)


class _StopRequest:
    """SIGINT handler for the duration of a run: ask to stop after the current step."""

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None

    def __enter__(self) -> _StopRequest:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        if self.requested:  # second Ctrl-C: stop at once
            raise KeyboardInterrupt
        self.requested = True

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)


class Master:
    """Co-simulation master over any components.

    Parameters
    ----------
    components : sequence of Component
        Everything to step (names unique).
    connections : mapping or sequence of Connection, optional
        Explicit links overriding the same-name default (``{target: source}``).
    algorithm : Algorithm
        Coupling scheme, extrapolation, step control.
    observers : sequence of Observer, optional
        Called at every accepted communication point.
    events : sequence of Event, optional
        Timed sets/ramps of inputs or parameters.
    hold : sequence of str, optional
        Inputs allowed without source (kept at their start value).
    wire_by_name : bool
        Feed inputs from same-name outputs where no connection says otherwise.

    Raises
    ------
    WiringError, AlgorithmError, ParameterError
        Before anything runs, when wiring, algorithm or events are inconsistent.
    """

    def __init__(
        self,
        components: Sequence[Component],
        connections: Mapping[str, str] | Sequence[Connection] = (),
        algorithm: Algorithm | None = None,
        observers: Sequence[Observer] = (),
        events: Sequence[Event] = (),
        hold: Sequence[str] = (),
        wire_by_name: bool = True,
    ) -> None:
        if algorithm is None:
            raise WiringError("Master needs an algorithm (e.g. Algorithm(step=0.01))")
        self.wiring = Wiring(components, connections, hold, by_name=wire_by_name)
        self.algorithm = algorithm
        self.observers = list(observers)
        overrides, self._parameter_tracks = self._split_events(events)
        self._tracks = [t for o in overrides for _, t in o] + [
            t for _, _, t in self._parameter_tracks]
        self.stepper = MacroStepper(self.wiring, algorithm, overrides)
        self.components = self.wiring.components
        self._t_end = self._t_try = 0.0

    def _split_events(
        self, events: Sequence[Event]
    ) -> tuple[list[list[tuple[int, EventTrack]]], list[tuple[Component, str, EventTrack]]]:
        by_target: dict[str, list[Event]] = {}
        for e in events:
            by_target.setdefault(e.target, []).append(e)
        overrides: list[list[tuple[int, EventTrack]]] = [[] for _ in self.wiring.components]
        params: list[tuple[Component, str, EventTrack]] = []
        for target, evs in by_target.items():
            comp_name, _, port_name = target.partition(".")
            if comp_name not in self.wiring.index:
                raise WiringError(f"event target '{target}': no component '{comp_name}'")
            ci = self.wiring.index[comp_name]
            comp = self.wiring.components[ci]
            spec = comp.port(port_name)
            track = EventTrack(evs)
            if spec.causality is Causality.INPUT:
                k = [p.name for p in comp.inputs].index(port_name)
                overrides[ci].append((k, track))
            elif spec.causality is Causality.PARAMETER:
                if not spec.tunable:
                    raise WiringError(
                        f"event target '{target}' is a parameter that is not tunable; it "
                        "cannot change during the run"
                    )
                if any(e.ramp > 0 and e.start is None for e in evs) and not isinstance(
                    comp.parameter_value(port_name), (int, float)
                ):
                    raise WiringError(f"event target '{target}': give the ramp a start value")
                params.append((comp, port_name, track))
            else:
                raise WiringError(
                    f"event target '{target}' is an output; events set inputs or parameters"
                )
        return overrides, params

    def _apply_parameter_events(self, t: float) -> None:
        for comp, name, track in self._parameter_tracks:
            if track.active(t):
                current = comp.parameter_value(name)
                current = float(current) if isinstance(current, (int, float)) else 0.0
                comp.set_parameter(name, track.value(t, current))

    # -- running ----------------------------------------------------------------------
    def run(self, t_stop: float, t0: float = 0.0) -> RunResult:
        """Run from ``t0`` to ``t_stop`` [s].

        Returns
        -------
        RunResult
            Status ``completed``, ``interrupted`` or ``failed`` (with ``error`` and
            ``failure_time``); partial results are in the observers.
        """
        alg = self.algorithm
        tick = alg.adaptive.grid if alg.adaptive is not None else alg.step
        clock = Clock(t0, t_stop, tick)
        result = RunResult(t_start=clock.t0, t_end=clock.t0, t_stop=clock.t_stop)
        stepper, wiring = self.stepper, self.wiring
        stepper.reset_clock()
        stepper.rollbacks = 0
        for track in self._tracks:
            track.reset()
        wall0 = time.perf_counter()
        started: list[Component] = []
        started_observers: list[Observer] = []
        t_now = clock.t0
        self._t_end = clock.t0  # last accepted communication point
        self._t_try = clock.t0  # end of the step being tried
        try:
            with _StopRequest() as stop:
                for comp in self.components:
                    started.append(comp)  # terminated even if its initialisation fails
                    comp.initialise(clock.t0)
                y = np.empty(wiring.n_slots)
                for ci, comp in enumerate(self.components):
                    y[stepper.slices[ci]] = comp.get_outputs()
                y[wiring.n_outputs:] = wiring.held_values
                stepper.refresh(y, clock.t0)
                self._check_finite(y, clock.t0)
                labels, units = wiring.output_labels, wiring.output_units
                for obs in self.observers:
                    obs.start(labels, units, clock.t0)
                    started_observers.append(obs)
                for obs in self.observers:
                    obs.record(clock.t0, y[: wiring.n_outputs])
                result.init_time = time.perf_counter() - wall0
                stepper.reset_clock()  # count only the step loop
                t_now = self._loop(clock, y, result, stop)
                result.t_end = t_now
                if stop.requested and t_now < clock.t_stop:
                    result.status = "interrupted"
                    result.failure_time = t_now
        except KeyboardInterrupt as exc:
            result.status, result.error, result.failure_time = "interrupted", exc, self._t_end
        except CosimError as exc:
            result.status, result.error = "failed", exc
            result.failure_time = exc.time if isinstance(exc, StepError) else self._t_try
        except Exception as exc:  # a component's own bug: still stop cleanly, say where
            result.status, result.error = "failed", exc
            result.failure_time = self._t_try
        finally:
            result.t_end = self._t_end
            result.rollbacks = stepper.rollbacks
            for comp in reversed(started):
                try:
                    comp.terminate()
                except Exception as exc:  # keep terminating the others
                    if result.error is None:
                        result.status, result.error = "failed", exc
            result.wall_time = time.perf_counter() - wall0
            if result.init_time == 0.0:  # stopped before the step loop began
                result.init_time = result.wall_time
            result.component_time = {
                c.name: float(s) for c, s in zip(self.components, stepper.component_time,
                                                 strict=True)
            }
            for obs in started_observers:
                obs.finish(result)
        return result

    def _check_finite(self, y: np.ndarray, t: float) -> None:
        # A finite sum means every value is finite (one reduction, cheap); a non-finite sum
        # may also be an overflow of huge finite values, so then look element by element.
        if math.isfinite(_sum(y)):
            return
        bad = ~np.isfinite(y[: self.wiring.n_outputs])
        if bad.any():
            names = [self.wiring.output_labels[i] for i in np.flatnonzero(bad)[:5]]
            raise StepError(t, "master", f"non-finite output(s): {', '.join(names)}")

    def _loop(self, clock: Clock, y: np.ndarray, result: RunResult, stop: _StopRequest) -> float:
        alg, stepper, wiring = self.algorithm, self.stepper, self.wiring
        if stepper.plain and alg.adaptive is None and algorithms.ONE_CALL:
            return self._loop_plain(clock, y, result, stop)
        ctl = (StepSizeController(alg.adaptive, clock.tick)
               if alg.adaptive is not None else None)
        ticks = 1 if ctl is None else ctl.clamp(alg.step / clock.tick)
        k = 0
        y_prev: np.ndarray | None = None
        h_prev = 0.0
        rejected_last = False
        n_out = wiring.n_outputs
        while k < clock.n_end and not stop.requested:
            k_next = min(k + ticks, clock.n_end)
            taken = k_next - k
            t, t_next = clock.time(k), clock.time(k_next)
            h = t_next - t
            self._t_try = t_next
            if self._parameter_tracks:
                self._apply_parameter_events(t)
            states = stepper.save() if alg.needs_rollback else None
            try:
                try:
                    outcome = stepper.step(t, h, y, y_prev, h_prev, states)
                except ComponentTerminated as end:
                    # FMI 2.0: the FMU ended the simulation; a normal end at the last
                    # communication point every component reached.
                    result.terminated_by, result.terminated_at = end.component, end.time
                    break
                except StepDiscarded as exc:
                    # A component gave up on this step but is intact: with rollback and room
                    # to shrink, redo the step at half the size; otherwise it stops the run.
                    if ctl is None:
                        raise StepError(exc.time, exc.component, f"{exc.message}. It discarded "
                                        "the step, and a fixed-step master cannot redo it "
                                        "smaller: use master.algorithm = 'adaptive' (needs "
                                        "components that can save their state)") from None
                    if taken <= ctl.min_ticks:
                        raise StepError(exc.time, exc.component, f"{exc.message}. It discarded "
                                        f"the step even at the smallest step {h:.6g} s "
                                        "(master.min_step)") from None
                    assert states is not None
                    stepper.restore(states)
                    result.rejected_steps += 1
                    result.discarded_steps += 1
                    ticks = ctl.clamp(taken / 2)
                    rejected_last = True
                    continue
                result.iterations += outcome.iterations
                if ctl is not None and outcome.error > 1.0 and taken > ctl.min_ticks:
                    assert states is not None
                    stepper.restore(states)
                    result.rejected_steps += 1
                    ticks = ctl.retry_ticks(taken, outcome.error, outcome.order)
                    rejected_last = True
                    continue
                self._check_finite(outcome.outputs, t_next)
            finally:
                if states is not None:
                    stepper.discard(states)
            if ctl is not None and outcome.error > 1.0:
                result.forced_steps += 1
            if not outcome.converged:
                result.unconverged_steps += 1
            y_prev, y, h_prev, k = y, outcome.outputs, h, k_next
            result.macro_steps += 1
            if h < result.min_step:
                result.min_step = h
            if h > result.max_step:
                result.max_step = h
            self._t_end = t_next
            values = y[:n_out]
            for obs in self.observers:
                obs.record(t_next, values)
            if ctl is not None:
                ticks = ctl.next_ticks(taken, outcome.error, outcome.order, rejected_last)
                rejected_last = False
        return self._t_end

    def _loop_plain(self, clock: Clock, y: np.ndarray, result: RunResult,
                    stop: _StopRequest) -> float:
        """:meth:`_loop` for a plain fixed-step algorithm (one pass a step, inputs held: no
        rollback, no step control), over :meth:`MacroStepper.plain_step`: the same steps,
        checks, results and errors, without the general loop's per-step bookkeeping."""
        stepper = self.stepper
        stepper.prepare()
        step = stepper.plain_step
        observers = tuple(self.observers)
        n_out = self.wiring.n_outputs
        tracks = bool(self._parameter_tracks)
        n_end, t0, tick, t_stop = clock.n_end, clock.t0, clock.tick, clock.t_stop
        k, t = 0, clock.time(0)
        min_h, max_h = result.min_step, result.max_step
        while k < n_end and not stop.requested:
            k += 1
            t_next = t_stop if k >= n_end else t0 + k * tick  # Clock.time(k)
            h = t_next - t
            self._t_try = t_next
            if tracks:
                self._apply_parameter_events(t)
            try:
                y = step(t, h, y)
            except ComponentTerminated as end:
                # FMI 2.0: the FMU ended the simulation; a normal end at the last
                # communication point every component reached.
                result.terminated_by, result.terminated_at = end.component, end.time
                break
            except StepDiscarded as exc:
                raise StepError(exc.time, exc.component, f"{exc.message}. It discarded "
                                "the step, and a fixed-step master cannot redo it "
                                "smaller: use master.algorithm = 'adaptive' (needs "
                                "components that can save their state)") from None
            if not math.isfinite(_sum(y)):
                self._check_finite(y, t_next)
            result.macro_steps += 1
            result.iterations += 1
            if h < min_h:
                min_h = result.min_step = h
            if h > max_h:
                max_h = result.max_step = h
            self._t_end = t = t_next
            values = y[:n_out]
            for obs in observers:
                obs.record(t_next, values)
        return self._t_end
