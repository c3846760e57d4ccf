"""Steering: the DS200 controlled differential with steering brakes, the pivot-turn demand,
and the torque split of independent electric drives.

Sign convention: ``steer`` > 0 turns left (positive yaw about z up, x forward, y left), so
the left track is the inner one.

Controlled differential: the differential gives each sprocket half the transmission torque
(equal split conserves power: P = T · mean sprocket speed); steering applies the inner
steering brake with ``|steer|`` × its capacity, so the net torque of the outer side is larger.
Pivot turn at standstill (``speed_ref`` 0, ``|steer|`` > 0): the DS200 cannot counter-rotate
its tracks; with the inner brake fully applied the differential drives the outer track alone
and the vehicle pivots about the locked inner track — what the real M113 does. The driver's
throttle for that is the pivot demand, ``|steer|`` × a pivot torque from data, which replaces
the cruise request while pivoting.

Independent electric drives: the outer side gets ``(1 + |steer|)/2`` of the request, the inner
``(1 − |steer|)/2``; at standstill the motors counter-rotate the tracks (a true spin turn).
"""

from __future__ import annotations

import control as ct

from .blocks import Kernel, block, consts, pmax, pmin


def pivot_demand_block(dt: float, *, pivot_torque: float, ref_deadband: float,
                       steer_deadband: float, name: str = "pivot") -> ct.NonlinearIOSystem:
    """Select the driver's torque request: cruise, or the pivot demand at zero reference.

    Inputs ``cruise_request`` [N·m], ``speed_ref`` [m/s], ``steer`` [-]. Output
    ``torque_request`` [N·m].
    """

    c = consts(pivot_torque, ref_deadband, steer_deadband)
    c_py = tuple(c.tolist())  # Python floats for the Python pass, the array for the compiled

    def out(t, x, u, p):
        return pivot_output(x, u, c_py)

    ins = ("cruise_request", "speed_ref", "steer")
    return block(name, ins, ("torque_request",), out, dt=dt, feedthrough={"torque_request": ins},
                 kernel=Kernel("pivot_out", None, c))


def controlled_differential_block(dt: float, *, steer_brake_max: float, brake_max_side: float,
                                  name: str = "differential") -> ct.NonlinearIOSystem:
    """DS200 controlled differential with steering brakes as a block.

    Inputs ``drive_torque`` [N·m, transmission output at the sprockets], ``brake_left``,
    ``brake_right`` [N·m, service brakes], ``steer`` [-]. Outputs ``sprocket_torque_left``,
    ``sprocket_torque_right``, ``brake_torque_left``, ``brake_torque_right`` [N·m].

    Parameters
    ----------
    steer_brake_max : float
        Steering-brake torque on the inner sprocket at ``|steer|`` = 1 [N·m].
    brake_max_side : float
        Brake capacity of one side [N·m]; service + steering braking is capped there.
    """

    c = consts(steer_brake_max, brake_max_side)
    c_py = tuple(c.tolist())

    def out(t, x, u, p):
        return differential_output(x, u, c_py)

    ins = ("drive_torque", "brake_left", "brake_right", "steer")
    outs = ("sprocket_torque_left", "sprocket_torque_right", "brake_torque_left",
            "brake_torque_right")
    return block(name, ins, outs, out, dt=dt,
                 feedthrough={"sprocket_torque_left": ins[:1], "sprocket_torque_right": ins[:1],
                              "brake_torque_left": ins[1:], "brake_torque_right": ins[1:]},
                 kernel=Kernel("differential_out", None, c))


# The laws, written once: over the inputs u and the constants c (a tuple of floats in the
# Python pass, the same numbers as an array in the compiled one, powertrain.kernels), x unused.

def pivot_output(x, u, c) -> tuple[float]:
    """``torque_request`` [N·m] of :func:`pivot_demand_block`; ``c``: pivot torque, reference
    and steer dead bands."""
    req, v_ref, steer = u[0], u[1], u[2]
    if abs(v_ref) < c[2] and abs(steer) > c[3]:
        return (abs(steer) * c[1],)
    return (req,)


def differential_output(x, u, c) -> tuple[float, float, float, float]:
    """Sprocket and brake torques [N·m] of :func:`controlled_differential_block`; ``c``:
    steering-brake torque at full steer, brake capacity of one side."""
    drive, bl, br, steer = u[0], u[1], u[2], u[3]
    s = pmax(-1.0, pmin(1.0, steer))
    steer_brake = abs(s) * c[1]
    if s > 0.0:
        bl += steer_brake
    elif s < 0.0:
        br += steer_brake
    half = 0.5 * drive
    return (half, half, pmin(bl, c[2]), pmin(br, c[2]))


def independent_split_block(dt: float, *, pivot_torque: float, ref_deadband: float,
                            steer_deadband: float, name: str = "split") -> ct.NonlinearIOSystem:
    """Torque split between two independent sprocket motors as a block.

    Inputs ``torque_request`` [N·m total], ``speed_ref`` [m/s], ``steer`` [-]. Outputs
    ``request_left``, ``request_right`` [N·m].
    """

    def out(t, x, u, p):
        req, v_ref, steer = u
        s = max(-1.0, min(1.0, steer))
        if abs(v_ref) < ref_deadband and abs(s) > steer_deadband:
            half = 0.5 * s * pivot_torque  # spin turn: left back, right forward for s > 0
            return (-half, half)
        outer, inner = 0.5 * (1 + abs(s)) * req, 0.5 * (1 - abs(s)) * req
        return (inner, outer) if s > 0 else (outer, inner)

    ins = ("torque_request", "speed_ref", "steer")
    return block(name, ins, ("request_left", "request_right"), out, dt=dt,
                 feedthrough={"request_left": ins, "request_right": ins})
