"""Characteristic limitation (paper Fig. 4): the requested sprocket torque, referred to the
crankshaft through the current gear and converter torque ratio, clipped to what the engine
can give at its present speed.

Outputs the engine torque request, the load (share of the available torque asked for, used by
the shift schedule) and the unmet part of a drive request at the sprockets (``saturation``,
≤ 0) for the controller's anti-windup.
"""

from __future__ import annotations

import control as ct

from .blocks import Kernel, block, clip, consts, pmax


def limiter_block(dt: float, efficiency: float, name: str = "limiter") -> ct.NonlinearIOSystem:
    """Characteristic limitation as a block.

    Inputs ``torque_request`` [N·m at the sprockets], ``ratio`` [-, signed overall],
    ``torque_ratio`` [-], ``engaged`` [0/1], ``torque_max``, ``torque_min`` [N·m, engine at
    its present speed]. Outputs ``engine_torque_request`` [N·m], ``load`` [0…1],
    ``saturation`` [N·m].

    Parameters
    ----------
    dt : float
        Sample period [s].
    efficiency : float
        Gearbox efficiency [-] (sprocket torque per input torque × ratio when driving).
    name : str
        Block name.
    """

    def out(t, x, u, p):
        return limitation(u[0], u[1], u[2], u[3], u[4], u[5], efficiency)

    ins = ("torque_request", "ratio", "torque_ratio", "engaged", "torque_max", "torque_min")
    return block(name, ins, ("engine_torque_request", "load", "saturation"), out, dt=dt,
                 feedthrough={k: ins for k in ("engine_torque_request", "load", "saturation")},
                 kernel=Kernel("limiter_out", None, consts(efficiency)))


def limitation(req: float, r: float, tr: float, engaged: float, t_max: float, t_min: float,
               efficiency: float) -> tuple[float, float, float]:
    """Engine torque request [N·m], load [0…1] and saturation [N·m]: the law of
    :func:`limiter_block` (its inputs in order, then the gearbox efficiency [-]), also
    compiled as is for the compiled pass (:mod:`powertrain.kernels`)."""
    gain = r * tr * efficiency  # sprocket torque per crankshaft torque, signed
    if engaged < 0.5 or gain == 0.0:
        wanted = pmax(req, 0.0)
        return (t_min, 1.0 if wanted > 0 else 0.0, -wanted)
    want = req / gain
    got = clip(want, t_min, t_max)
    load = clip(got / t_max, 0.0, 1.0) if t_max > 0 else 0.0
    short = (got - want) * gain if want > 0 else 0.0
    return (got, load, short)
