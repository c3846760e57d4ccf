"""Helpers shared by the power-train blocks: the block constructor and a scalar table.

A block is a ``control.nlsys`` with named signals plus a ``feedthrough`` declaration (which
inputs each output depends on directly). The declaration lets
:class:`powertrain.schedule.InterconnectSchedule` evaluate an interconnection in one ordered
pass and refuse algebraic loops when the power train is built. Block functions work on plain
sequences of floats (no numpy array arithmetic), so the same functions serve python-control
and the fast path.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import Any

import control as ct
import numpy as np

Fn = Callable[[float, Sequence[float], Sequence[float], Mapping[str, Any]], Sequence[float]]


def block(
    name: str,
    inputs: Sequence[str],
    outputs: Sequence[str],
    outfcn: Fn,
    *,
    feedthrough: Mapping[str, Sequence[str]],
    dt: float,
    states: Sequence[str] = (),
    updfcn: Fn | None = None,
    initial_state: Sequence[float] = (),
    params: Mapping[str, float] | None = None,
    parameter_bounds: Mapping[str, tuple[float, float]] | None = None,
    kernel: Kernel | None = None,
) -> ct.NonlinearIOSystem:
    """Make a named discrete-time ``control.nlsys`` block with declared feedthrough.

    Parameters
    ----------
    name : str
        Block name (the prefix of its signals in the interconnection).
    inputs, outputs, states : sequence of str
        Signal and state names.
    outfcn, updfcn : callable
        ``f(t, x, u, params)`` returning the outputs, resp. the next state.
    feedthrough : mapping
        For each output, the inputs it depends on directly (missing output: none).
    dt : float
        Sample period [s].
    initial_state : sequence of float
        Default initial state (``sys.initial_state``), read by :class:`IOSystemStepper`.
    params : mapping, optional
        python-control parameters (defaults) the functions read from their ``params`` argument;
        names are global in an interconnection, so prefix them with the block name.
    parameter_bounds : mapping, optional
        Physical range ``(lo, hi)`` of each parameter, checked by :class:`IOSystemStepper`.
    kernel : Kernel, optional
        The functions' compiled twin (built-in blocks), for a compiled schedule pass.
    """
    unknown = set(feedthrough) - set(outputs)
    if unknown:
        raise ValueError(f"block '{name}': feedthrough names unknown outputs {sorted(unknown)}")
    extra = {"states": list(states)} if states else {}
    sys = ct.nlsys(updfcn if states else None, outfcn, name=name, inputs=list(inputs),
                   outputs=list(outputs), dt=dt, params=dict(params or {}), **extra)
    sys.parameter_bounds = dict(parameter_bounds or {})
    sys.feedthrough = {k: tuple(v) for k, v in feedthrough.items()}
    sys.initial_state = tuple(float(v) for v in initial_state)
    sys.kernel = kernel
    if len(sys.initial_state) != len(states):
        raise ValueError(f"block '{name}': {len(states)} states, {len(initial_state)} initial")
    return sys


#: Where :func:`square`'s exponent 2.0 is kept in every constants array.
C_TWO = 0


def square(v: float, c) -> float:
    """``v ** 2`` as Python computes it (the C library's pow), with the exponent read from the
    constants ``c`` so that a compiler cannot turn it into ``v * v`` (which differs in the
    last bit for 0.08 % of values)."""
    return math.pow(v, c[C_TWO])


@dataclass(frozen=True)
class Kernel:
    """A block's compiled twin (:mod:`powertrain.kernels`, imported only when used).

    Attributes
    ----------
    out : str
        Name of the function in :mod:`powertrain.kernels`, ``out(x, u, c) -> tuple`` of the
        block's outputs.
    upd : str or None
        Name of ``upd(x, u, c) -> tuple``, its next state (None: no state).
    consts : numpy.ndarray or callable
        float64 constants (``consts[C_TWO]`` is 2.0), or a function of the block's
        python-control parameters giving them.
    """

    out: str
    upd: str | None
    consts: np.ndarray | Callable[[Mapping[str, Any]], np.ndarray]

    def constants(self, params: Mapping[str, Any]) -> np.ndarray:
        """The constants for the block's current python-control ``params`` (a block whose
        functions read parameters builds them from those)."""
        return self.consts(params) if callable(self.consts) else self.consts


def consts(*values: float | Sequence[float]) -> np.ndarray:
    """A constants array: 2.0 (for :func:`square`) then ``values`` (numbers, or packed tables
    from :func:`table_consts`), flattened."""
    flat = [2.0]
    for v in values:
        if isinstance(v, (int, float)):
            flat.append(float(v))
        else:
            flat.extend(float(e) for e in v)
    return np.array(flat, dtype=np.float64)


def table_consts(table) -> list[float]:
    """A :class:`powertrain.blocks.Table` packed for :func:`table_at`: its length, abscissae,
    ordinates and slopes."""
    return [float(len(table.x)), *table.x, *table.y, *table._slopes]


def table_at(c, o: int, v: float) -> float:
    """The table packed at ``c[o:]`` (:func:`table_consts`) at ``v``: linear between its
    points, constant beyond its ends. ``c`` is a tuple of floats in the Python pass and the
    same numbers as an array in the compiled one (:mod:`powertrain.kernels`)."""
    n = int(c[o])
    xs, ys = o + 1, o + 1 + n
    if v <= c[xs]:
        return c[ys]
    if v >= c[xs + n - 1]:
        return c[ys + n - 1]
    i = bisect_right(c, v, xs, xs + n) - 1 - xs
    return c[ys + i] + c[ys + n + i] * (v - c[xs + i])


class Table:
    """Piecewise-linear table y(x), constant beyond its ends; fast for Python floats.

    Parameters
    ----------
    x : sequence of float
        Strictly increasing abscissa.
    y : sequence of float
        Ordinates, same length.
    """

    __slots__ = ("_slopes", "packed", "x", "y")

    def __init__(self, x: Sequence[float], y: Sequence[float]) -> None:
        self.x = tuple(float(v) for v in x)
        self.y = tuple(float(v) for v in y)
        if len(self.x) != len(self.y) or len(self.x) < 2:
            raise ValueError("a table needs two or more (x, y) pairs of equal length")
        if any(b <= a for a, b in pairwise(self.x)):
            raise ValueError("table abscissa must be strictly increasing")
        self._slopes = tuple((y1 - y0) / (x1 - x0) for x0, x1, y0, y1 in
                             zip(self.x, self.x[1:], self.y, self.y[1:], strict=False))
        self.packed = tuple(table_consts(self))

    def __call__(self, v: float) -> float:
        """Interpolated value at ``v``."""
        return table_at(self.packed, 0, v)

    def slope(self, v: float) -> float:
        """dy/dx at ``v`` (0 beyond the ends)."""
        x = self.x
        if v <= x[0] or v >= x[-1]:
            return 0.0
        return self._slopes[bisect_right(x, v) - 1]

    @property
    def max(self) -> float:
        """Largest ordinate."""
        return max(self.y)


def clip(v: float, lo: float, hi: float) -> float:
    """``v`` limited to ``[lo, hi]``."""
    return lo if v < lo else hi if v > hi else v


def pmax(a: float, b: float) -> float:
    """Python's ``max(a, b)`` written out (the first unless the second is larger), so that a
    law compiled for the compiled pass keeps its semantics (NaN, signed zeros)."""
    return b if b > a else a


def pmin(a: float, b: float) -> float:
    """Python's ``min(a, b)`` written out (the first unless the second is smaller)."""
    return b if b < a else a
