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

from .blocks import Kernel, block, consts


def pivot_demand_block(dt: float, *, pivot_torque: float, ref_deadband: float,
                       steer_deadband: float, name: str = "pivot") -> ct.NonlinearIOSystem:
    """Select the driver's torque request: cruise, or the pivot demand at zero reference.

    Inputs ``cruise_request`` [N·m], ``speed_ref`` [m/s], ``steer`` [-]. Output
    ``torque_request`` [N·m].
    """

    def out(t, x, u, p):
        req, v_ref, steer = u
        if abs(v_ref) < ref_deadband and abs(steer) > steer_deadband:
            return (abs(steer) * pivot_torque,)
        return (req,)

    ins = ("cruise_request", "speed_ref", "steer")
    return block(name, ins, ("torque_request",), out, dt=dt, feedthrough={"torque_request": ins},
                 kernel=Kernel("pivot_out", None,
                               consts(pivot_torque, ref_deadband, steer_deadband)))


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

    def out(t, x, u, p):
        drive, bl, br, steer = u
        s = max(-1.0, min(1.0, steer))
        steer_brake = abs(s) * steer_brake_max
        if s > 0.0:
            bl += steer_brake
        elif s < 0.0:
            br += steer_brake
        half = 0.5 * drive
        return (half, half, min(bl, brake_max_side), min(br, brake_max_side))

    ins = ("drive_torque", "brake_left", "brake_right", "steer")
    outs = ("sprocket_torque_left", "sprocket_torque_right", "brake_torque_left",
            "brake_torque_right")
    return block(name, ins, outs, out, dt=dt,
                 feedthrough={"sprocket_torque_left": ins[:1], "sprocket_torque_right": ins[:1],
                              "brake_torque_left": ins[1:], "brake_torque_right": ins[1:]},
                 kernel=Kernel("differential_out", None,
                               consts(steer_brake_max, brake_max_side)))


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
