"""Service brakes: braking when the vehicle is faster than its reference, holding at rest.

The brake request is the part of the (signed) torque request the drive did not deliver:
``residual = request − drive torque``. Moving forward, a negative residual (the controller
asks to slow down more than engine braking or regeneration gives) is braked; moving backward,
a positive one. At rest with a zero reference and no steering the brakes hold the vehicle.
Brake torques are never negative and never above the brake capacity.
"""

from __future__ import annotations

import control as ct

from .blocks import Kernel, block, clip, consts


def brake_block(dt: float, *, max_total: float, hold_speed: float, ref_deadband: float,
                steer_deadband: float, name: str = "brake") -> ct.NonlinearIOSystem:
    """Service-brake logic as a block.

    Inputs ``speed``, ``speed_ref`` [m/s], ``steer`` [-], ``residual`` [N·m]. Outputs
    ``service_brake`` [N·m, total ≥ 0], ``brake_left``, ``brake_right`` [N·m, half each].

    Parameters
    ----------
    dt : float
        Sample period [s].
    max_total : float
        Brake capacity of both sides together [N·m].
    hold_speed : float
        Below this speed the vehicle counts as at rest [m/s].
    ref_deadband, steer_deadband : float
        A reference [m/s] or steer [-] within these counts as zero.
    name : str
        Block name.
    """

    def out(t, x, u, p):
        b = service_brake(u[0], u[1], u[2], u[3], max_total, hold_speed, ref_deadband,
                          steer_deadband)
        return (b, 0.5 * b, 0.5 * b)

    ins = ("speed", "speed_ref", "steer", "residual")
    return block(name, ins, ("service_brake", "brake_left", "brake_right"), out, dt=dt,
                 feedthrough={k: ins for k in ("service_brake", "brake_left", "brake_right")},
                 kernel=Kernel("brake_out", None,
                               consts(max_total, hold_speed, ref_deadband, steer_deadband)))


def service_brake(v: float, v_ref: float, steer: float, residual: float, max_total: float,
                  hold_speed: float, ref_deadband: float, steer_deadband: float) -> float:
    """The service-brake torque [N·m, total ≥ 0]: the law of :func:`brake_block`, also
    compiled as is for the compiled pass (:mod:`powertrain.kernels`).

    Speeds [m/s], steer [-], residual and capacity [N·m] as in :func:`brake_block`.
    """
    if abs(v_ref) < ref_deadband and abs(steer) < steer_deadband and abs(v) < hold_speed:
        return max_total
    if v > 0.0:
        return clip(-residual, 0.0, max_total)
    if v < 0.0:
        return clip(residual, 0.0, max_total)
    return 0.0
