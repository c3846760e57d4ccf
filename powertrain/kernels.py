"""Compiled (numba) twins of the built-in blocks' functions, for a compiled schedule pass.

A built-in block carries ``block.kernel`` (:class:`powertrain.blocks.Kernel`): the names of
compiled functions here,
``out(x, u, c)`` and ``upd(x, u, c)`` over its state tuple ``x``, input tuple ``u`` and its
constants ``c`` (a float64 array made when the block is built), computing what the block's
Python ``outfcn``/``updfcn`` compute, operation for operation, so the same values bit for bit
(``tests/powertrain/test_pt_compiled.py``). :meth:`powertrain.schedule.InterconnectSchedule.
compile_numba` strings them into one compiled pass when every block of an interconnection has
one; a block without (a user's own) keeps the whole interconnection on the Python pass.

Bit for bit needs Python's semantics where the compiler's differ:

* ``v ** 2`` in Python is the C library's ``pow`` (not always ``v * v``: 0.08 % of random
  values differ in the last bit); :func:`square` calls ``pow`` with an exponent the compiler
  cannot see (read from the constants), so it cannot be turned into ``v * v``;
* ``min``/``max`` of two values: Python's (the first unless the second is smaller / larger),
  written out as :func:`pmin` and :func:`pmax`;
* tables: :class:`powertrain.blocks.Table`'s lookup, the bisection of ``bisect_right``.

Where a block module writes its law once as a plain function (``brake.service_brake``,
``limiter.limitation``, ``shift_schedule.shift_update``), the twin compiles that same source,
and the blocks' scalar helpers (``clip``, ``pmin``, ``pmax``) are made callable from compiled
code as they are: one copy of each equation for both passes. None of these functions is
cached on disk by itself (numba's own cache checks only the defining file, and they compile
code of several files): only the pass that strings them together is, named by a hash over
:data:`PASS_SOURCES`, so an edit of any of those files compiles the pass again.
"""

from __future__ import annotations

import math

from numba import njit
from numba.extending import register_jitable

from . import blocks, brake, limiter, shift_schedule
from .blocks import C_TWO


@njit
def square(v, c):
    """``v ** 2`` as Python computes it (the C library's pow)."""
    return math.pow(v, c[C_TWO])


PASS_SOURCES = ("kernels.py", "blocks.py", "brake.py", "limiter.py", "shift_schedule.py")
"""The files of this package whose code a compiled pass holds (its cache key)."""

# The blocks' scalar helpers and the laws a block module writes once for both passes, used
# here as they are (numba compiles the same source): one copy of each equation.
clip = register_jitable(blocks.clip)
pmin = register_jitable(blocks.pmin)
pmax = register_jitable(blocks.pmax)
_service_brake = njit(brake.service_brake)
_limitation = njit(limiter.limitation)
for _helper in (shift_schedule.shift_ratio, shift_schedule.gear_for_speed,
                shift_schedule.start_gear):
    register_jitable(_helper)
_shift_output = njit(shift_schedule.shift_output)
_shift_update = njit(shift_schedule.shift_update)


@njit
def table(c, o, v):
    """:class:`powertrain.blocks.Table` at ``v``, packed at ``c[o:]`` by :func:`table_consts`."""
    n = int(c[o])
    xs = o + 1
    ys = xs + n
    ss = ys + n
    if v <= c[xs]:
        return c[ys]
    if v >= c[xs + n - 1]:
        return c[ys + n - 1]
    lo, hi = 0, n
    while lo < hi:  # bisect_right
        mid = (lo + hi) // 2
        if v < c[xs + mid]:
            hi = mid
        else:
            lo = mid + 1
    i = lo - 1
    return c[ys + i] + c[ss + i] * (v - c[xs + i])


# -- cruise (powertrain.cruise) -----------------------------------------------------------
# consts: kp, ki, dt, tracking_time

@njit
def cruise_p_out(x, u, c):
    return (c[1] * (u[1] - u[0]),)


@njit
def cruise_pi_out(x, u, c):
    return (c[1] * (u[1] - u[0]) + x[0],)


@njit
def cruise_pi_upd(x, u, c):
    return (x[0] + c[3] * (c[2] * (u[1] - u[0]) + u[2] / c[4]),)


# -- pivot demand (powertrain.steering) ---------------------------------------------------
# consts: pivot_torque, ref_deadband, steer_deadband

@njit
def pivot_out(x, u, c):
    req, v_ref, steer = u[0], u[1], u[2]
    if abs(v_ref) < c[2] and abs(steer) > c[3]:
        return (abs(steer) * c[1],)
    return (req,)


# -- controlled differential (powertrain.steering) ----------------------------------------
# consts: steer_brake_max, brake_max_side

@njit
def differential_out(x, u, c):
    drive, bl, br, steer = u[0], u[1], u[2], u[3]
    s = pmax(-1.0, pmin(1.0, steer))
    steer_brake = abs(s) * c[1]
    if s > 0.0:
        bl += steer_brake
    elif s < 0.0:
        br += steer_brake
    half = 0.5 * drive
    return (half, half, pmin(bl, c[2]), pmin(br, c[2]))


# -- brake (powertrain.brake) -------------------------------------------------------------
# consts: max_total, hold_speed, ref_deadband, steer_deadband

@njit
def brake_out(x, u, c):
    b = _service_brake(u[0], u[1], u[2], u[3], c[1], c[2], c[3], c[4])
    return (b, 0.5 * b, 0.5 * b)


# -- limiter (powertrain.limiter) ---------------------------------------------------------
# consts: efficiency

@njit
def limiter_out(x, u, c):
    return _limitation(u[0], u[1], u[2], u[3], u[4], u[5], c[1])


# -- gearbox (powertrain.gearbox) ---------------------------------------------------------
# consts: efficiency

@njit
def gearbox_out(x, u, c):
    eta = c[1]
    w_in = 0.5 * (u[0] + u[1]) * u[2]
    t_in = u[3]
    loss = eta if t_in * w_in >= 0.0 else 1.0 / eta
    limit_loss = eta if w_in >= 0.0 else 1.0 / eta
    return (w_in, t_in * u[2] * loss, u[4] * abs(u[2]) * limit_loss)


# -- rigid coupling (powertrain.coupling) -------------------------------------------------

@njit
def coupling_out(x, u, c):
    t_eng, t_max, w, engaged = u[0], u[1], pmax(u[2], 0.0), u[3] > 0.5
    if not engaged:
        return (w, 0.0, 1.0, 0.0, 0.0)
    return (w, t_eng, 1.0, t_eng * w, t_max)


# -- engine (powertrain.engine) -----------------------------------------------------------
# consts: idle_speed, idle_band, rated_speed, high_idle_speed, indicated_efficiency,
# lower_heating_value, idle_governor (0/1), then the full-load and friction tables
ENGINE_TABLES = 8


@njit
def engine_out(x, u, c):
    speed, request = u[0], u[1]
    high, rated = c[4], c[3]
    hi = clip((high - speed) / (high - rated), 0.0, 1.0)
    lo = pmin(clip((c[1] - speed) / c[2], 0.0, 1.0), hi) if c[7] > 0.5 else 0.0
    o_full = ENGINE_TABLES
    o_friction = o_full + 3 * int(c[o_full])
    friction = table(c, o_friction, speed)
    span = table(c, o_full, speed) - friction
    fuel = clip((request - friction) / span, lo, hi) if span > 0 else lo
    torque = friction + fuel * span
    indicated = fuel * span * pmax(speed, 0.0)
    fuel_rate = indicated / (c[5] * c[6])
    return (torque, friction + hi * span, friction + lo * span, fuel_rate, torque * speed)


# -- torque converter (powertrain.converter) ----------------------------------------------
# consts: inertia, dt, engage_ratio, engage_speed, release_speed, overrun blend, w_min,
# then the capacity and torque-ratio tables
CONVERTER_TABLES = 8


@njit
def _converter_torques(c, w_pump, w_turbine):
    o_cap = CONVERTER_TABLES
    o_tr = o_cap + 3 * int(c[o_cap])
    blend = c[6]
    if w_pump < c[7]:
        return 0.0, 0.0, table(c, o_tr, 0.0)
    nu = w_turbine / w_pump
    if nu < 0.0:
        nu = 0.0
    if nu <= 1.0 - blend:
        tp = square(w_pump / table(c, o_cap, nu), c)
        tr = table(c, o_tr, nu)
        return tp, tr * tp, tr
    if nu >= 1.0 + blend:
        tp = -(square(w_turbine / table(c, o_cap, 1.0 / nu), c))
        return tp, tp, 1.0
    a, b = 1.0 - blend, 1.0 + blend
    tpa = square(w_pump / table(c, o_cap, a), c)
    tpb = -(square(w_pump * b / table(c, o_cap, 1.0 / b), c))
    s = (nu - a) / (b - a)
    tra = table(c, o_tr, a)
    tp = (1 - s) * tpa + s * tpb
    tt = (1 - s) * tra * tpa + s * tpb
    return tp, tt, (1 - s) * tra + s


@njit
def _converter_start(x, u, c):
    if x[1] < -0.5 and u[3] > 0.5:
        return pmax(x[0], u[2]), u[2] >= c[4]
    return x[0], x[1] > 0.5


@njit
def converter_out(x, u, c):
    w_e, locked = _converter_start(x, u, c)
    t_eng, t_max, w_t, engaged = u[0], u[1], u[2], u[3] > 0.5
    if locked and engaged:
        return (w_t, t_eng, 1.0, 1.0, t_eng * w_t, t_max)
    if not engaged:
        return (w_e, 0.0, table(c, CONVERTER_TABLES + 3 * int(c[CONVERTER_TABLES]), 0.0),
                0.0, 0.0, 0.0)
    tp, tt, tr = _converter_torques(c, w_e, w_t)
    return (w_e, tt, tr, 0.0, tp * w_e, pmax(tt, 0.0))


@njit
def converter_upd(x, u, c):
    inertia, dt = c[1], c[2]
    w_e, locked = _converter_start(x, u, c)
    t_eng, w_t, engaged = u[0], u[2], u[3] > 0.5
    if x[1] < -0.5 and not engaged:
        w_next = w_e + dt * t_eng / inertia
        return (pmax(w_next, 0.0), -1.0)
    if locked and engaged:
        still = w_t >= c[5]
        return (w_t, 1.0 if still else 0.0)
    tp = _converter_torques(c, w_e, w_t)[0] if engaged else 0.0
    dw = pmax(1e-3 * w_e, 1e-3)
    dtp = ((_converter_torques(c, w_e + dw, w_t)[0] - tp) / dw) if engaged else 0.0
    w_next = w_e + dt * (t_eng - tp) / (inertia + dt * pmax(dtp, 0.0))
    w_next = pmax(w_next, 0.0)
    engage = (engaged and w_t >= c[4]
              and w_t >= c[3] * pmax(w_next, c[7]))
    return (w_t, 1.0) if engage else (w_next, 0.0)


# -- shift schedule (powertrain.shift_schedule): its law, compiled as written there ---------

@njit
def shift_out(x, u, c):
    return _shift_output(x, u, c)


@njit
def shift_upd(x, u, c):
    return _shift_update(x, u, c)
