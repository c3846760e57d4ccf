"""Advance any python-control ``NonlinearIOSystem`` over a host's macro steps.

The host (the co-simulation master, an FMU adapter) holds the input constant over each macro
step ``[t, t + dt]`` and asks for outputs at the step's start. Discrete-time systems get their
update applied once per sample period, with the sample instants on the integer grid
``k · dt_s`` (never an accumulated float), so the result does not depend on the host's macro
step as long as it is a multiple of the sample period. Continuous-time systems are integrated
with fixed-step RK4 sub-steps no longer than ``max_internal_step``.

Interconnections of blocks that declare their direct feedthrough are evaluated through
:class:`powertrain.schedule.InterconnectSchedule` (one compiled, ordered pass per sample for
outputs and update together, the same equations as python-control's fixed-point sweep); any
other system through its own ``_rhs``/``_out``. Outputs asked for are kept with the block
inputs the state update reads, so a step from the same time and input runs only the update:
a master that asks for the outputs after the step and again after refreshing the inputs
pays for one update per sample, not two.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from control.nlsys import InterconnectedSystem, NonlinearIOSystem

from .errors import ContractError, StepperError
from .schedule import InterconnectSchedule

#: Relative tolerance for "a host step is a multiple of the sample period".
GRID_TOLERANCE = 1e-9
#: Internal RK4 step for continuous systems when none is given [s].
DEFAULT_MAX_INTERNAL_STEP = 1e-3

_NDARRAY = np.ndarray
_FLOAT64 = np.dtype(np.float64)


def _fast_schedule(sys: NonlinearIOSystem) -> InterconnectSchedule | None:
    if not isinstance(sys, InterconnectedSystem):
        return None
    if not all(hasattr(b, "feedthrough") for b in sys.syslist):
        return None
    return InterconnectSchedule(sys)


class IOSystemStepper:
    """Advance a ``control.NonlinearIOSystem`` (continuous or discrete-time) over host steps.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        The system. Discrete-time systems need a numeric sample period ``sys.dt > 0``.
    x0 : array_like, optional
        Initial state; by default ``sys.initial_state`` if the system has one, else zeros.
    params : mapping, optional
        Parameter values passed to the system's functions (python-control ``params``).
    max_internal_step : float, optional
        Longest RK4 sub-step for continuous-time systems [s]; default 1 ms.
    compiled : bool
        A discrete-time interconnection whose blocks all have compiled twins (the built-in
        ones) is evaluated by the numba pass of
        :meth:`~powertrain.schedule.InterconnectSchedule.compile_numba` (the same results bit
        for bit, ~1 µs a pass instead of ~8); off by default (a host that steps long enough to
        pay for loading it, ~0.3 s from the cache, turns it on).

    Attributes
    ----------
    input_names, output_names, state_names : tuple of str
        Port and state names, in the order of the vectors exchanged.
    sample_period : float
        Sample period of a discrete-time system [s]; 0 for a continuous one.
    """

    def __init__(
        self,
        sys: NonlinearIOSystem,
        x0: Any = None,
        params: Mapping[str, Any] | None = None,
        max_internal_step: float | None = None,
        compiled: bool = False,
    ) -> None:
        if not isinstance(sys, NonlinearIOSystem):
            raise ContractError(str(getattr(sys, "name", sys)),
                                f"expected a control.NonlinearIOSystem, got {type(sys).__name__}")
        self.sys = sys
        self.name = str(sys.name)
        self.input_names: tuple[str, ...] = tuple(sys.input_labels)
        self.output_names: tuple[str, ...] = tuple(sys.output_labels)
        self.state_names: tuple[str, ...] = tuple(sys.state_labels)
        self._nu, self._nx = len(self.input_names), len(self.state_names)
        bounds = getattr(sys, "parameter_bounds", {})
        for key, value in (params or {}).items():
            if key in bounds:
                lo, hi = bounds[key]
                if not (isinstance(value, int | float) and lo <= value <= hi):
                    raise ContractError(self.name, f"parameter '{key}' must be a number in "
                                        f"[{lo:g}, {hi:g}], got {value!r}")
        sys._update_params(dict(params) if params else None)

        dt = sys.dt
        if dt is True:
            raise ContractError(self.name, "discrete-time system with unspecified sample period "
                                "(dt=True); give it a numeric dt")
        self.sample_period = float(dt) if dt else 0.0
        if max_internal_step is None:
            max_internal_step = DEFAULT_MAX_INTERNAL_STEP
        if not (math.isfinite(max_internal_step) and max_internal_step > 0):
            raise ContractError(self.name, f"max_internal_step must be > 0 s, got "
                                f"{max_internal_step!r}")
        self.max_internal_step = float(max_internal_step)

        if x0 is None:
            x0 = getattr(sys, "initial_state", None)
        x = np.zeros(self._nx) if x0 is None else np.asarray(x0, dtype=float).reshape(-1)
        if x.shape != (self._nx,):
            raise ContractError(self.name, f"initial state has {x.size} values, the system has "
                                f"{self._nx} states {self.state_names}")
        if not np.all(np.isfinite(x)):
            raise ContractError(self.name, "initial state is not finite")
        self._x: Sequence[float] = tuple(x.tolist())
        self._schedule = _fast_schedule(sys)
        self._compiled = self._schedule.compile() if self._schedule is not None else None
        #: Whether the numba pass evaluates the system (see ``compiled``).
        self.compiled = False
        if self._schedule is not None:
            self._outputs_fn = self._schedule.outputs_fn
            self._update_fn = self._schedule.update_fn
            numba_pass = (self._schedule.compile_numba()
                          if compiled and self.sample_period > 0 else None)
            if numba_pass is not None:
                self._compiled, self._outputs_fn, self._update_fn = numba_pass
                self.compiled = True
        # (t, u, outputs, what the update reads) of the last outputs at the current state
        self._cache: tuple[float, tuple[float, ...], list[float], tuple[Any, ...]] | None = None
        # the array pass (exchange, outputs_into): the state as an array beside the tuple,
        # the last outputs, their input and their block inputs for the update, with flags
        # saying which of state tuple and array is current and whether the cache holds
        self._arrays = None
        if self.compiled:
            self._arrays = self._schedule.compile_numba_arrays()
        if self._arrays is not None:  # [x, u of the last outputs, their kept, y, flag]
            n_y = len(self.output_names)
            o_y = self._schedule.buffer_size - 1 - n_y
            self._views = []
            for _ in range(2):  # the current buffer, and the next sample's (speculative)
                b = np.zeros(self._schedule.buffer_size)
                self._views.append((b, b[: self._nx], b[self._nx: self._nx + self._nu],
                                    b[o_y: o_y + n_y]))
            self._buffer, self._xa, self._ku, self._y = self._views[0]
            self._spare = self._views[1][0]
        # the inputs (as bytes) the spare buffer's sample was computed for, when it holds one
        self._spec_u: bytes | None = None
        self._grid: tuple[float, int] | None = None  # a host step checked, its samples
        self._u_shape = (self._nu,)
        self._array_valid = False  # _xa equals _x
        self._array_ahead = False  # _xa is the state, _x behind it
        self._kept_t: float | None = None  # time of the array cache (None: empty)

    # -- state --------------------------------------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        """A copy of the current state (for save/restore/rollback)."""
        self._sync_tuple()
        return np.array(self._x, dtype=float)

    @state.setter
    def state(self, value: Any) -> None:
        x = np.asarray(value, dtype=float).reshape(-1)
        if x.shape != (self._nx,) or not np.all(np.isfinite(x)):
            raise StepperError(math.nan, self.name,
                               f"state must be {self._nx} finite values, got {x.size}")
        self._x = tuple(x.tolist())
        self._cache = None
        self._array_valid = self._array_ahead = False
        self._kept_t = self._spec_u = None

    def _sync_tuple(self) -> None:
        """The state tuple brought up to the array after the array pass stepped it."""
        if self._array_ahead:
            self._x = tuple(self._xa.tolist())
            self._array_ahead = False
            self._cache = None

    # -- evaluation ---------------------------------------------------------------------------
    def _check_input(self, t: float, u: Any) -> tuple[float, ...]:
        uu = tuple(u.tolist()) if isinstance(u, np.ndarray) and u.ndim == 1 else tuple(
            float(v) for v in np.asarray(u, dtype=float).reshape(-1))
        if len(uu) != self._nu:
            raise StepperError(t, self.name, f"input has {len(uu)} values, expected "
                               f"{self._nu} {self.input_names}")
        if not math.isfinite(sum(uu)):  # one test for any NaN or infinity (or overflow)
            for name, v in zip(self.input_names, uu, strict=True):
                if not math.isfinite(v):
                    raise StepperError(t, self.name, f"input '{name}' is {v}")
        return uu

    def _outputs_at(self, t: float, uu: tuple[float, ...]) -> list[float]:
        """Outputs at the current state, cached with what the update reads for the same
        (t, u): a host asks for outputs at several inputs (a master's refresh after the step)
        and steps from the last, so the update runs once per sample, not once per ask."""
        c = self._cache
        if c is not None and c[0] == t and c[1] == uu:
            return c[2]
        y, kept = self._outputs_fn(t, self._x, uu)
        self._cache = (t, uu, y, kept)
        return y

    def _next_state(self, t: float, uu: tuple[float, ...]) -> list[float]:
        """The state after the sample at ``t`` with ``u``: from the cached outputs' pass when
        it was at the same (t, u), else one whole pass."""
        c = self._cache
        if c is not None and c[0] == t and c[1] == uu:
            return self._update_fn(t, self._x, c[3])
        return self._compiled(t, self._x, uu)[1]

    def outputs(self, t: float, u: Any) -> np.ndarray:
        """Outputs y(t, x, u) at the current state.

        Parameters
        ----------
        t : float
            Time [s].
        u : array_like
            Inputs in the order of :attr:`input_names`.

        Returns
        -------
        numpy.ndarray
            Outputs in the order of :attr:`output_names`.
        """
        self._sync_tuple()
        uu = self._check_input(t, u)
        if self._compiled is not None:
            values = self._outputs_at(t, uu)
            y = np.array(values, dtype=float)
            if math.isfinite(sum(values)):  # one test on the list (cheaper than y.sum())
                return y
        else:
            y = np.asarray(self.sys._out(t, np.array(self._x), np.array(uu)), dtype=float)
        if not math.isfinite(y.sum()):
            bad = [n for n, v in zip(self.output_names, y, strict=True) if not math.isfinite(v)]
            if bad:
                raise StepperError(t, self.name, f"outputs {bad} are not finite")
        return y

    def advance(self, t: float, dt: float, u: Any) -> None:
        """Advance the state from ``t`` to ``t + dt`` with ``u`` held constant.

        Parameters
        ----------
        t : float
            Start of the host step [s]; on the sample grid for discrete-time systems.
        dt : float
            Host step [s] > 0; a whole multiple of the sample period for discrete-time systems.
        u : array_like
            Inputs in the order of :attr:`input_names`.

        Raises
        ------
        StepperError
            If the step is off the sample grid, an input is not finite, or the state diverges.
        """
        self._sync_tuple()
        if not (math.isfinite(dt) and dt > 0):
            raise StepperError(t, self.name, f"host step must be > 0 s, got {dt!r}")
        uu = self._check_input(t, u)
        if self._nx == 0:
            return
        self._array_valid = False  # the tuple moves on; the array pass starts from it
        self._kept_t = self._spec_u = None
        if self.sample_period > 0:
            self._advance_discrete(t, dt, uu)
        else:
            self._advance_continuous(t, dt, uu)
        if not math.isfinite(sum(self._x)):
            bad = [n for n, v in zip(self.state_names, self._x, strict=True)
                   if not math.isfinite(v)]
            if bad:
                raise StepperError(t + dt, self.name, f"states {bad} are not finite")

    # -- the array pass (issue 14) --------------------------------------------------------------
    @property
    def array_pass(self) -> bool:
        """Whether :meth:`exchange` and :meth:`outputs_into` can serve (the compiled pass of a
        discrete-time interconnection of built-in blocks)."""
        return self._arrays is not None

    def _array_input(self, u: Any) -> bool:
        """Whether ``u`` is what the array pass takes: a C-contiguous float64 vector of the
        inputs."""
        return (u.__class__ is _NDARRAY and u.dtype is _FLOAT64 and u.shape == self._u_shape
                and u.flags.c_contiguous)

    def _sync_array(self) -> None:
        """The state array brought up to the tuple after :meth:`advance` moved it."""
        if not self._array_valid:
            self._sync_tuple()
            self._xa[:] = self._x
            self._array_valid = True

    def exchange(self, t: float, dt: float, u: Any) -> np.ndarray | None:
        """:meth:`advance` from ``t`` by ``dt`` with ``u``, then :meth:`outputs` at ``t + dt``
        with ``u``, in one compiled call over arrays: the same state and outputs bit for bit
        (the same block calls on the same values, and the outputs' cache as :meth:`advance`
        and :meth:`outputs` keep it).

        Parameters
        ----------
        t, dt : float
            Start [s] and size [s] of the host step.
        u : numpy.ndarray
            Inputs (float64, in the order of :attr:`input_names`).

        Returns
        -------
        numpy.ndarray or None
            The outputs: this stepper's own array, valid until its next call (do not write
            to it). None, with nothing changed, where the array pass does not serve (no
            array pass, another input type, a step off the sample grid, a value that is not
            finite): then call :meth:`advance` and :meth:`outputs`, which say what is wrong.
        """
        arrays = self._arrays
        if arrays is None or not self._array_input(u):
            return None
        ts = self.sample_period
        grid = self._grid
        if grid is None or grid[0] != dt:  # advance's checks of the step, once per size
            if not (math.isfinite(dt) and dt > 0):
                return None
            n = round(dt / ts)
            if n < 1 or abs(n * ts - dt) > GRID_TOLERANCE * max(dt, ts):
                return None
            grid = self._grid = (dt, n)
        k0 = round(t / ts)
        if abs(k0 * ts - t) > GRID_TOLERANCE * max(abs(t), ts):
            return None
        t_k = k0 * ts
        t_out = t + dt
        spec, self._spec_u = self._spec_u, None
        if (spec is not None and grid[1] == 1 and self._kept_t == t_k
                and u.tobytes() == spec):
            # the sample the last outputs_into computed for this very input: its buffer is
            # the state and the outputs (the update from the cached pass, as below)
            current, self._views = self._views[1], self._views[::-1]
            self._buffer, self._xa, self._ku, self._y = current
            self._spare = self._views[1][0]
            self._array_ahead = True
            self._cache = None
            self._kept_t = t_out
            return self._y
        self._sync_array()
        # advance: the first sample from the cached outputs' pass when at the same (t, u)
        total = arrays[0](k0, grid[1], ts, t_out, self._kept_t == t_k, self._buffer, u)
        if not math.isfinite(total):  # nothing was written
            return None
        self._array_ahead = True
        self._cache = None
        self._kept_t = t_out
        return self._y

    def outputs_into(self, t: float, u: Any) -> np.ndarray | None:
        """:meth:`outputs` at ``t`` with ``u`` in one compiled call over arrays (the same
        values bit for bit).

        Returns
        -------
        numpy.ndarray or None
            The outputs, as :meth:`exchange` gives them; None, with nothing changed, where
            the array pass does not serve: then call :meth:`outputs`.
        """
        arrays = self._arrays
        if arrays is None or not self._array_input(u):
            return None
        self._sync_array()
        self._spec_u = None
        spare = self._spare
        total = arrays[1](t, self._kept_t == t, self._buffer, u, spare)
        if not math.isfinite(total):  # nothing was written
            return None
        self._kept_t = t
        if spare[-1] == 1.0:  # the next sample, if its input is this one bit for bit
            self._spec_u = self._ku.tobytes()
        return self._y

    def _advance_discrete(self, t: float, dt: float, uu: tuple[float, ...]) -> None:
        ts = self.sample_period
        n = round(dt / ts)
        k0 = round(t / ts)
        if n < 1 or abs(n * ts - dt) > GRID_TOLERANCE * max(dt, ts):
            raise StepperError(t, self.name, f"host step {dt:.9g} s is not a whole multiple of "
                               f"the sample period {ts:.9g} s; use a step of k × {ts:.9g} s")
        if abs(k0 * ts - t) > GRID_TOLERANCE * max(abs(t), ts):
            raise StepperError(t, self.name, f"step start {t:.9g} s is not on the sample grid "
                               f"k × {ts:.9g} s")
        ev = self._compiled
        if ev is not None:
            self._x = self._next_state(k0 * ts, uu)
            for k in range(k0 + 1, k0 + n):
                self._x = ev(k * ts, self._x, uu)[1]
            self._cache = None
        else:
            x = np.array(self._x)
            u = np.array(uu)
            for k in range(k0, k0 + n):
                x = np.asarray(self.sys._rhs(k * ts, x, u), dtype=float).reshape(-1)
            self._x = x.tolist()
            self._cache = None

    def _rhs(self, t: float, x: np.ndarray, uu: tuple[float, ...]) -> np.ndarray:
        if self._compiled is not None:
            return np.array(self._compiled(t, x.tolist(), uu)[1])
        return np.asarray(self.sys._rhs(t, x, np.array(uu)), dtype=float).reshape(-1)

    def _advance_continuous(self, t: float, dt: float, uu: tuple[float, ...]) -> None:
        n = max(1, math.ceil(dt / self.max_internal_step - GRID_TOLERANCE))
        h = dt / n
        x = np.array(self._x)
        for i in range(n):
            ti = t + i * h
            k1 = self._rhs(ti, x, uu)
            k2 = self._rhs(ti + h / 2, x + h / 2 * k1, uu)
            k3 = self._rhs(ti + h / 2, x + h / 2 * k2, uu)
            k4 = self._rhs(ti + h, x + h * k3, uu)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self._x = x.tolist()
        self._cache = None
