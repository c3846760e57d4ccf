"""The driver as a component, and timed events.

The driver outputs ``speed_ref`` [m/s] and ``steer`` [-1…1], each from a piecewise-linear
table over time or over travelled distance, and the ``distance`` travelled [m] (measured
whether or not a table is over distance). Distance is either integrated from the vehicle's
``speed`` input (exact for the input held over each step) or taken from its ``x`` input
(distance = x − x at start; this makes the outputs depend directly on ``x``, which is fine
because the vehicle's ``x`` is a state).

:class:`Event` sets or ramps any input or parameter of any component at a time; the master
applies events (an event on an input overrides its wired value from the event time on; an
event on a parameter calls ``set_parameter``, which for an FMU needs a tunable parameter).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..errors import ParameterError
from .base import Causality, Component, PortSpec


class Table:
    """Piecewise-linear table ``y(s)``, held constant beyond its ends.

    Parameters
    ----------
    points : sequence of (float, float)
        ``(s, y)`` pairs with strictly increasing ``s``; at least one pair.
    where : str
        What the table is, for error messages (e.g. ``"driver.speed"``).
    """

    def __init__(self, points: Sequence[tuple[float, float]], where: str = "table") -> None:
        arr = np.asarray(points, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 1:
            raise ParameterError(where, "points", f"expected a list of (s, value) pairs, got "
                                 f"{points!r}")
        if not np.all(np.isfinite(arr)):
            raise ParameterError(where, "points", "every entry must be a finite number")
        if np.any(np.diff(arr[:, 0]) <= 0):
            raise ParameterError(where, "points", "the first column must strictly increase")
        self.s, self.y = arr[:, 0].copy(), arr[:, 1].copy()
        self._xs, self._ys = self.s.tolist(), self.y.tolist()

    def __call__(self, s: float) -> float:
        """``numpy.interp(s, self.s, self.y)`` for one point, operation for operation (the
        same value bit for bit, tested), without numpy's per-call cost (issue 14)."""
        xs, ys = self._xs, self._ys
        s = float(s)
        if len(xs) == 1:  # numpy: the one value, whatever s (NaN too)
            return ys[0]
        if s != s:  # NaN in, NaN out
            return s
        j = bisect_right(xs, s) - 1
        if j < 0:
            return ys[0]
        if j >= len(xs) - 1 or xs[j] == s:
            return ys[j]
        slope = (ys[j + 1] - ys[j]) / (xs[j + 1] - xs[j])
        value = slope * (s - xs[j]) + ys[j]
        if value != value:  # numpy's fallback from the right end of the interval
            value = slope * (s - xs[j + 1]) + ys[j + 1]
            if value != value and ys[j] == ys[j + 1]:
                value = ys[j]
        return value


@dataclass(frozen=True)
class Schedule:
    """A driver signal: a table over time [s] or over travelled distance [m]."""

    table: Table
    over: Literal["time", "distance"] = "time"

    def __post_init__(self) -> None:
        if self.over not in ("time", "distance"):
            raise ParameterError("driver", "over", f"expected 'time' or 'distance', got "
                                 f"{self.over!r}")


class DriverComponent(Component):
    """Speed reference and steering as a component.

    Parameters
    ----------
    speed : Schedule
        ``speed_ref`` [m/s] over time or distance.
    steer : Schedule, optional
        ``steer`` [-1…1] over time or distance; 0 if not given. Values outside [-1, 1] are
        refused.
    distance_from : {"speed", "x"}
        Where travelled distance comes from when a schedule is over distance.
    name : str
        Component name.
    """

    def __init__(
        self,
        speed: Schedule,
        steer: Schedule | None = None,
        distance_from: Literal["speed", "x"] = "speed",
        name: str = "driver",
    ) -> None:
        super().__init__(name)
        if distance_from not in ("speed", "x"):
            raise ParameterError(name, "distance_from",
                                 f"expected 'speed' or 'x', got {distance_from!r}")
        if steer is not None and (np.max(np.abs(steer.table.y)) > 1.0):
            raise ParameterError(name, "steer", "steering values must lie in [-1, 1]")
        self.speed, self.steer = speed, steer
        self.distance_from = distance_from
        uses_distance = speed.over == "distance" or (steer is not None
                                                     and steer.over == "distance")
        # distance is always measured (the results' distance column), also when no table
        # is over distance: then it feeds no output
        ports = []
        if distance_from == "speed":
            ports.append(PortSpec("speed", Causality.INPUT, "m/s", start=0.0,
                                  description="vehicle forward speed, integrated to distance"))
        else:
            ports.append(PortSpec("x", Causality.INPUT, "m", start=0.0,
                                  description="vehicle position; distance = x - x at start"))
        deps = ("x",) if uses_distance and distance_from == "x" else ()
        ports += [
            PortSpec("speed_ref", Causality.OUTPUT, "m/s", depends_on=deps,
                     description="speed reference"),
            PortSpec("steer", Causality.OUTPUT, "1", depends_on=deps,
                     description="steering input, -1..1, positive to the left"),
            PortSpec("distance", Causality.OUTPUT, "m", depends_on=deps,
                     description="travelled distance as the driver sees it"),
        ]
        self._set_ports(ports)
        self._uses_x = distance_from == "x"
        self._t = 0.0
        self._distance = 0.0
        self._u = np.zeros(len(self.inputs))
        self._x_start: float | None = None
        self._out = np.zeros(3)  # exchange's outputs

    @property
    def can_save_state(self) -> bool:
        """The driver's state is three numbers; always savable."""
        return True

    def initialise(self, t0: float) -> None:
        """Start at ``t0`` with zero distance."""
        self._t, self._distance, self._x_start = float(t0), 0.0, None

    def set_inputs(self, values: np.ndarray) -> None:
        """Speed [m/s] or x [m], when the driver uses distance."""
        if values.size and not math.isfinite(float(values[0])):
            raise ParameterError(self.name, self.inputs[0].name,
                                 f"non-finite input {values[0]!r} at t = {self._t:g} s")
        self._u = np.array(values, dtype=float)
        if self._uses_x and self._x_start is None:
            self._x_start = float(values[0])

    def do_step(self, t: float, h: float) -> None:
        """Advance time; integrate distance from the held speed."""
        if self.inputs and not self._uses_x:
            self._distance += float(self._u[0]) * h
        self._t = t + h

    def _current_distance(self) -> float:
        if self._uses_x:
            return 0.0 if self._x_start is None else float(self._u[0]) - self._x_start
        return self._distance

    def get_outputs(self) -> np.ndarray:
        """``speed_ref``, ``steer``, ``distance`` at the current time."""
        s = self._current_distance()
        t, speed, steer = self._t, self.speed, self.steer
        return np.array([speed.table(t if speed.over == "time" else s),
                         steer.table(t if steer.over == "time" else s) if steer else 0.0, s])

    def exchange(self, t: float, h: float, inputs: np.ndarray) -> np.ndarray:
        """:meth:`set_inputs`, :meth:`do_step` and :meth:`get_outputs` in one call (the same
        values and errors; the inputs array is kept, not copied: the caller does not use it
        again)."""
        if inputs.size:
            v = inputs.item(0)
            if not math.isfinite(v):
                self.set_inputs(inputs)  # raises, naming the input
            self._u = inputs
            if self._uses_x:
                if self._x_start is None:
                    self._x_start = v
            else:
                self._distance += v * h
        else:
            self._u = inputs
        self._t = t = t + h
        # get_outputs, into this driver's own array (the master copies it)
        s = self._current_distance()
        speed, steer, out = self.speed, self.steer, self._out
        out[0] = speed.table(t if speed.over == "time" else s)
        out[1] = steer.table(t if steer.over == "time" else s) if steer else 0.0
        out[2] = s
        return out

    def save_state(self) -> object:
        """Time, distance, inputs and x at start."""
        return (self._t, self._distance, self._u.copy(), self._x_start)

    def restore_state(self, state: object) -> None:
        """Back to a saved state."""
        t, d, u, x0 = state  # type: ignore[misc]
        self._t, self._distance, self._u, self._x_start = t, d, u.copy(), x0


@dataclass(frozen=True)
class Event:
    """Set or ramp an input or parameter of a component at a time.

    Parameters
    ----------
    time : float
        When the event starts [s].
    target : str
        ``component.port``: an input (its wired value is overridden from ``time`` on) or a
        parameter (set through ``set_parameter``).
    value : float
        Value reached (SI unit of the target).
    ramp : float
        Duration [s] of a linear ramp to ``value``; 0 sets it at once.
    start : float, optional
        Value at the ramp's start; by default the target's value when the event begins
        (the wired input value, or the parameter value set last).
    """

    time: float
    target: str
    value: float
    ramp: float = 0.0
    start: float | None = None

    def __post_init__(self) -> None:
        where = f"event at {self.time!r} s on {self.target!r}"
        for name in ("time", "value", "ramp"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(where, name, f"expected a finite number, got {v!r}")
        if self.ramp < 0:
            raise ParameterError(where, "ramp", f"must be >= 0 s, got {self.ramp}")
        if self.start is not None and not math.isfinite(self.start):
            raise ParameterError(where, "start", f"expected a finite number, got {self.start}")
        comp, sep, port = self.target.partition(".")
        if not sep or not comp or not port:
            raise ParameterError(where, "target", "expected 'component.port'")


class EventTrack:
    """The events on one target, in time order, as a value over time.

    Before the first event the wired (or current) value passes through. Each event starts
    from the value the target has when it begins, unless it gives ``start``.

    Parameters
    ----------
    events : sequence of Event
        Events on the same target.
    """

    def __init__(self, events: Sequence[Event]) -> None:
        self.events = sorted(events, key=lambda e: e.time)
        targets = {e.target for e in self.events}
        if len(targets) != 1:
            raise ParameterError("events", "target", f"one track per target, got {targets}")
        for a, b in zip(self.events, self.events[1:], strict=False):
            if b.time < a.time + a.ramp:
                raise ParameterError(
                    f"event at {b.time} s on {b.target}", "time",
                    f"starts before the ramp of the event at {a.time} s ends"
                )
        self.target = self.events[0].target
        self.reset()

    def reset(self) -> None:
        """Forget the start values captured by a previous run."""
        self._starts: list[float | None] = [e.start for e in self.events]

    def active(self, t: float) -> bool:
        """Whether an event has begun by time ``t``."""
        return t >= self.events[0].time

    def value(self, t: float, current: float) -> float:
        """Target value at time ``t`` [s], given the value it would have without events."""
        k = -1
        for i, e in enumerate(self.events):
            if t >= e.time:
                k = i
        if k < 0:
            return current
        e = self.events[k]
        if e.ramp == 0.0 or t >= e.time + e.ramp:
            return e.value
        if self._starts[k] is None:
            # The value when the event begins: the previous event's end value, or the
            # current (wired) value the first time this event is seen.
            self._starts[k] = self.events[k - 1].value if k > 0 else current
        s0 = self._starts[k]
        assert s0 is not None
        return s0 + (e.value - s0) * (t - e.time) / e.ramp
