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

    # -- state --------------------------------------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        """A copy of the current state (for save/restore/rollback)."""
        return np.array(self._x, dtype=float)

    @state.setter
    def state(self, value: Any) -> None:
        x = np.asarray(value, dtype=float).reshape(-1)
        if x.shape != (self._nx,) or not np.all(np.isfinite(x)):
            raise StepperError(math.nan, self.name,
                               f"state must be {self._nx} finite values, got {x.size}")
        self._x = tuple(x.tolist())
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
        if not (math.isfinite(dt) and dt > 0):
            raise StepperError(t, self.name, f"host step must be > 0 s, got {dt!r}")
        uu = self._check_input(t, u)
        if self._nx == 0:
            return
        if self.sample_period > 0:
            self._advance_discrete(t, dt, uu)
        else:
            self._advance_continuous(t, dt, uu)
        if not math.isfinite(sum(self._x)):
            bad = [n for n, v in zip(self.state_names, self._x, strict=True)
                   if not math.isfinite(v)]
            if bad:
                raise StepperError(t + dt, self.name, f"states {bad} are not finite")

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
