"""The built-in blocks' laws compiled (numba), for a compiled schedule pass.

A built-in block carries ``block.kernel`` (:class:`powertrain.blocks.Kernel`): the names of
compiled functions here, ``out(x, u, c)`` and ``upd(x, u, c)`` over its state tuple ``x``,
input tuple ``u`` and its constants ``c`` (a float64 array made when the block is built).
Each block module writes its law once, as plain functions over those (or over scalars); its
Python ``outfcn``/``updfcn`` call them with the constants as a tuple of floats, and this module
compiles the same source: one copy of each equation, the same values bit for bit in both
passes (``tests/powertrain/test_pt_compiled.py``).
:meth:`powertrain.schedule.InterconnectSchedule.compile_numba` strings them into one compiled
pass when every block of an interconnection has one; a block without (a user's own) keeps the
whole interconnection on the Python pass.

Bit for bit needs Python's semantics where the compiler's differ, and the laws are written
with them:

* ``v ** 2`` in Python is the C library's ``pow`` (not always ``v * v``: 0.08 % of random
  values differ in the last bit): :func:`powertrain.blocks.square` calls ``pow`` with an
  exponent the compiler cannot see (read from the constants);
* ``min``/``max`` of two values: Python's (the first unless the second is smaller / larger),
  written out as :func:`powertrain.blocks.pmin` and :func:`powertrain.blocks.pmax`;
* tables: :func:`powertrain.blocks.table_at` bisects with the standard library's
  ``bisect_right``, given here to the compiler as the same bisection.

None of these functions is cached on disk by itself (numba's own cache checks only the
defining file, and they compile code of several files): only the pass that strings them
together is, named by a hash over :data:`PASS_SOURCES`, so an edit of any of those files
compiles the pass again.
"""

from __future__ import annotations

import bisect

from numba import njit
from numba.extending import overload, register_jitable

from . import (
    blocks,
    brake,
    converter,
    coupling,
    cruise,
    engine,
    gearbox,
    limiter,
    shift_schedule,
    steering,
)

PASS_SOURCES = ("kernels.py", "blocks.py", "brake.py", "converter.py", "coupling.py",
                "cruise.py", "engine.py", "gearbox.py", "limiter.py", "shift_schedule.py",
                "steering.py")
"""The files of this package whose code a compiled pass holds (its cache key)."""


@overload(bisect.bisect_right)
def _bisect_right(a, x, lo, hi):
    """The standard library's ``bisect_right(a, x, lo, hi)`` for compiled code."""
    def impl(a, x, lo, hi):
        while lo < hi:
            mid = (lo + hi) // 2
            if x < a[mid]:
                hi = mid
            else:
                lo = mid + 1
        return lo
    return impl


# The blocks' helpers, callable from compiled code as they are.
for _helper in (blocks.clip, blocks.pmin, blocks.pmax, blocks.square, blocks.table_at,
                shift_schedule.shift_ratio, shift_schedule.gear_for_speed,
                shift_schedule.start_gear, engine.speed_point, engine.fuel_rate_at,
                converter._torque_ratio_table, converter.start_speed, converter.converter_torques,
                converter.torques_now):
    register_jitable(_helper)

# The laws, compiled from their modules' source.
_service_brake = njit(brake.service_brake)
_limitation = njit(limiter.limitation)
_proportional = njit(cruise.proportional)
_cruise_integral = njit(cruise.cruise_integral)
_response = njit(engine.response)
_converter_output = njit(converter.converter_output)
_converter_update = njit(converter.converter_update)
pivot_out = njit(steering.pivot_output)
differential_out = njit(steering.differential_output)
gearbox_out = njit(gearbox.gearbox_output)
coupling_out = njit(coupling.coupling_output)
shift_out = njit(shift_schedule.shift_output)
shift_upd = njit(shift_schedule.shift_update)


# The blocks' out/upd over (x, u, c) where a law takes its constants as scalars.

# cruise (powertrain.cruise), consts: kp, ki, dt, tracking_time
@njit
def cruise_p_out(x, u, c):
    return (_proportional(c[1], u[0], u[1]),)


@njit
def cruise_pi_out(x, u, c):
    return (_proportional(c[1], u[0], u[1]) + x[0],)


@njit
def cruise_pi_upd(x, u, c):
    return (_cruise_integral(c[2], c[3], c[4], u[0], u[1], u[2], x[0]),)


# brake (powertrain.brake), consts: max_total, hold_speed, ref_deadband, steer_deadband
@njit
def brake_out(x, u, c):
    b = _service_brake(u[0], u[1], u[2], u[3], c[1], c[2], c[3], c[4])
    return (b, 0.5 * b, 0.5 * b)


# limiter (powertrain.limiter), consts: efficiency
@njit
def limiter_out(x, u, c):
    return _limitation(u[0], u[1], u[2], u[3], u[4], u[5], c[1])


@njit
def engine_out(x, u, c):
    return _response(c, engine.speed_point(c, u[0]), u[0], u[1])


@njit
def converter_out(x, u, c):
    return _converter_output(x, u, c, converter.torques_now(x, u, c))


@njit
def converter_upd(x, u, c):
    return _converter_update(x, u, c, converter.torques_now(x, u, c))
