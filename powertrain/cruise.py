"""Cruise controller (the driver): speed error → total sprocket torque request.

Proportional as in the paper (the gain stands for the driver, Rubinstein & Hitron 2004,
Fig. 4) or PI. The PI integrator has back-calculation anti-windup (Åström & Hägglund): it is
driven by ``k_i e + s / T_t`` where ``s`` = delivered − requested drive torque (fed back
from the limiter or the motors), so it stops growing while the request is clipped.
"""

from __future__ import annotations

import math

import control as ct

from .blocks import Kernel, block, consts


def cruise_block(dt: float, kp: float, ki: float = 0.0, tracking_time: float = math.inf,
                 name: str = "cruise") -> ct.NonlinearIOSystem:
    """The cruise controller as a block; gains are the parameters ``<name>_kp``, ``<name>_ki``.

    P (``ki == 0``): inputs ``speed``, ``speed_ref`` [m/s]; no state. PI: one more input
    ``saturation`` [N·m, delivered − requested drive torque] and the state ``integral``
    [N·m]. Output ``torque_request`` [N·m, total at the sprockets, negative = brake].

    Parameters
    ----------
    dt : float
        Sample period [s].
    kp : float
        Proportional gain [N·m/(m/s)] > 0.
    ki : float
        Integral gain [N·m/m] >= 0.
    tracking_time : float
        Anti-windup tracking time constant [s] > 0 (PI only).
    name : str
        Block name.
    """
    if not (kp > 0 and ki >= 0 and tracking_time > 0):
        raise ValueError(f"cruise '{name}': need kp > 0, ki >= 0, tracking time > 0; got "
                         f"{kp}, {ki}, {tracking_time}")
    # the gains are python-control parameters, so a scenario can change the driver
    k_p, k_i = f"{name}_kp", f"{name}_ki"
    if ki == 0.0:
        return block(name, ("speed", "speed_ref"), ("torque_request",),
                     lambda t, x, u, p: (proportional(p[k_p], u[0], u[1]),), dt=dt,
                     feedthrough={"torque_request": ("speed", "speed_ref")},
                     params={k_p: kp}, parameter_bounds={k_p: (0.0, math.inf)},
                     kernel=Kernel("cruise_p_out", None,
                                   lambda p: consts(p[k_p], 0.0, dt, tracking_time)))

    def out(t, x, u, p):
        return (proportional(p[k_p], u[0], u[1]) + x[0],)

    def upd(t, x, u, p):
        return (cruise_integral(p[k_i], dt, tracking_time, u[0], u[1], u[2], x[0]),)

    return block(name, ("speed", "speed_ref", "saturation"), ("torque_request",), out,
                 updfcn=upd, states=("integral",), initial_state=(0.0,), dt=dt,
                 feedthrough={"torque_request": ("speed", "speed_ref")},
                 params={k_p: kp, k_i: ki},
                 parameter_bounds={k_p: (0.0, math.inf), k_i: (0.0, math.inf)},
                 kernel=Kernel("cruise_pi_out", "cruise_pi_upd",
                               lambda p: consts(p[k_p], p[k_i], dt, tracking_time)))


# The law, written once (also compiled as is for the compiled pass, powertrain.kernels).

def proportional(kp: float, v: float, v_ref: float) -> float:
    """The proportional torque request [N·m]: ``kp`` [N·m/(m/s)] times the speed error
    ``v_ref - v`` [m/s] (the PI adds its integral)."""
    return kp * (v_ref - v)


def cruise_integral(ki: float, dt: float, tracking_time: float, v: float, v_ref: float,
                    saturation: float, integral: float) -> float:
    """The PI integral [N·m] one sample ``dt`` [s] on: driven by ``ki`` [N·m/m] times the
    speed error [m/s] and by the saturation [N·m] over the tracking time [s]."""
    return integral + dt * (ki * (v_ref - v) + saturation / tracking_time)
