"""Automatic gear selection: direction, neutral at rest, shifts by speed and load.

States: engaged gear (−1 reverse, 0 neutral, 1…n), target gear, samples left in the shift and
samples since the last shift (whole numbers: exact timers). Up-shift when the gearbox input
speed exceeds the load-dependent up-shift speed, down-shift below the down-shift speed;
hysteresis comes from the ratio step (checked by :meth:`GearSet.load`) and a minimum time in
gear. A shift (also engaging from neutral) takes
``shift_time`` during which no torque is transmitted. Direction changes and neutral happen only
at rest; a vehicle already moving when a gear is engaged gets the gear that suits its speed.

The run starts with the selector already in drive, as a driver starts a real vehicle: the first
sample engages at once, with no shift time, the gear the schedule picks for the start (first
or reverse from rest when the reference asks to move, the gear for the speed on a moving
start, neutral when the reference is zero). Before, every run spent its first ``shift_time``
in neutral and then engaged with a torque spike.
"""

from __future__ import annotations

import control as ct

from .blocks import Kernel, block, consts, pmax, pmin
from .gearbox import GearSet


def shift_schedule_block(gears: GearSet, dt: float, *, hold_speed: float, ref_deadband: float,
                         steer_deadband: float, name: str = "shift") -> ct.NonlinearIOSystem:
    """Gear selector as a block.

    Inputs ``speed``, ``speed_ref`` [m/s], ``steer`` [-], ``sprocket_speed_left``,
    ``sprocket_speed_right`` [rad/s], ``load`` [0…1]. Outputs ``gear`` [-], ``ratio`` [-,
    signed overall ratio of the engaged gear], ``engaged`` [0/1]. No direct feedthrough.

    Parameters
    ----------
    gears : GearSet
        Ratios and schedule.
    dt : float
        Sample period [s].
    hold_speed : float
        Speed below which the vehicle counts as at rest [m/s].
    ref_deadband, steer_deadband : float
        A reference speed [m/s] or steer [-] within these counts as zero.
    """
    n = len(gears.forward)
    ratio = {g: gears.overall_ratio(g) for g in range(-1, n + 1)}
    up0, up1 = gears.up_no_load, gears.up_full_load - gears.up_no_load
    down0, down1 = gears.down_no_load, gears.down_full_load - gears.down_no_load
    # timers count whole samples, so they are exact (no accumulated float)
    shift_samples = float(max(1, round(gears.shift_time / dt)))
    dwell_samples = float(round(gears.min_time_in_gear / dt))
    first = -9.0  # target-gear value of the initial state: the start's gear is still to pick
    c = consts(n, up0, up1, down0, down1, shift_samples, dwell_samples, first, hold_speed,
               ref_deadband, steer_deadband, [ratio[g] for g in range(-1, n + 1)])
    c_py = tuple(c.tolist())  # Python floats for the Python pass, the array for the compiled

    def out(t, x, u, p):
        return shift_output(x, u, c_py)

    def upd(t, x, u, p):
        return shift_update(x, u, c_py)

    return block(name, ("speed", "speed_ref", "steer", "sprocket_speed_left",
                        "sprocket_speed_right", "load"),
                 ("gear", "ratio", "engaged"), out, updfcn=upd,
                 states=("gear", "target_gear", "shift_samples_left", "samples_in_gear"),
                 dt=dt, initial_state=(0.0, first, 0.0, dwell_samples), feedthrough={},
                 kernel=Kernel("shift_out", "shift_upd", c))


# The law, written once: over the state x, the inputs u and the constants c (a tuple of floats
# in the Python pass, the same numbers as an array in the compiled one, powertrain.kernels):
# n (forward gears), up0, up1, down0, down1, shift_samples, dwell_samples, first, hold_speed,
# ref_deadband, steer_deadband, then the overall ratios of gears -1, 0, 1 ... n.
SHIFT_RATIOS = 12
"""Index in the constants of the ratio of gear -1."""


def shift_ratio(c, g: int) -> float:
    """Overall ratio of gear ``g`` [-]."""
    return c[SHIFT_RATIOS + 1 + g]


def gear_for_speed(c, w_mean: float, load: float) -> int:
    """The lowest forward gear whose gearbox input speed at ``w_mean`` [rad/s] of the
    sprockets is below the up-shift speed at ``load`` [0…1]; the top gear if none."""
    n = int(c[1])
    for g in range(1, n + 1):
        if abs(w_mean * shift_ratio(c, g)) < c[2] + load * c[3]:
            return g
    return n


def start_gear(u, c) -> int:
    """The gear the first sample engages (see the module notes)."""
    v, v_ref, steer = u[0], u[1], u[2]
    ref_deadband, steer_deadband, hold_speed = c[10], c[11], c[9]
    wants = 1 if v_ref > ref_deadband else -1 if v_ref < -ref_deadband else 0
    if wants == 0 and abs(steer) > steer_deadband:
        wants = 1
    if wants == 0 or (abs(v) >= hold_speed and (v > 0) != (wants > 0)):
        return 0  # no demand, or moving against it: direction changes only at rest
    if wants < 0:
        return -1
    if abs(v) < hold_speed:
        return 1
    return gear_for_speed(c, 0.5 * (u[3] + u[4]), pmin(pmax(u[5], 0.0), 1.0))


def shift_output(x, u, c) -> tuple[float, float, float]:
    """Outputs ``gear``, ``ratio`` [-] and ``engaged`` [0/1]."""
    g = round(x[0])
    return (float(g), shift_ratio(c, g), 1.0 if (g != 0 and x[2] <= 0.0) else 0.0)


def shift_update(x, u, c) -> tuple[float, float, float, float]:
    """The next state: gear, target gear, samples left in the shift, samples in gear."""
    n = int(c[1])
    up0, up1, down0, down1 = c[2], c[3], c[4], c[5]
    shift_samples, dwell_samples, first = c[6], c[7], c[8]
    hold_speed, ref_deadband, steer_deadband = c[9], c[10], c[11]
    if x[1] == first:
        g0 = float(start_gear(u, c))
        return (g0, g0, 0.0, 0.0)
    g, timer, dwell = round(x[0]), x[2], x[3] + 1.0
    if timer > 0.0:
        if timer <= 1.0:  # shift completes: the target gear is engaged
            return (x[1], x[1], 0.0, 0.0)
        return (x[0], x[1], timer - 1.0, dwell)
    v, v_ref, steer, load = u[0], u[1], u[2], pmin(pmax(u[5], 0.0), 1.0)
    at_rest = abs(v) < hold_speed
    wants = 1 if v_ref > ref_deadband else -1 if v_ref < -ref_deadband else 0
    if wants == 0 and abs(steer) > steer_deadband:
        wants = 1  # pivot turn: drive the outer track forward in first gear
    direction = (1 if g > 0 else 0) - (1 if g < 0 else 0)
    new = g
    if wants == 0:
        if at_rest:
            new = 0
    elif direction != wants:
        if g == 0 and wants > 0 and not at_rest and v > 0:
            new = gear_for_speed(c, 0.5 * (u[3] + u[4]), load)
        elif at_rest:
            new = 1 if wants > 0 else -1
    elif g > 0 and dwell >= dwell_samples:
        w_in = abs(0.5 * (u[3] + u[4]) * shift_ratio(c, g))
        if g < n and w_in > up0 + load * up1:
            new = g + 1
        elif g > 1 and w_in < down0 + load * down1:
            new = g - 1
    if new != g:
        return (x[0], float(new), shift_samples, dwell)
    return (x[0], x[0], 0.0, dwell)
