"""Rigid coupling of engine and gearbox: the paper's power train without a converter.

Engine speed = gearbox input speed (sprocket speed × overall ratio) and engine torque passes
to the gearbox; the engine inertia is lumped into the sprocket (Rubinstein & Hitron 2004,
sect. 2.3). Below zero the engine speed is held at 0 (a lumped engine does not run backwards;
the full-load curve is flat below its first point, the paper's idealisation of a slipping
clutch at start).
"""

from __future__ import annotations

import control as ct

from .blocks import Kernel, block, consts, pmax


def rigid_coupling_block(dt: float, name: str = "coupling") -> ct.NonlinearIOSystem:
    """The rigid coupling as a block.

    Inputs ``engine_torque``, ``torque_max`` [N·m], ``turbine_speed`` [rad/s, gearbox input],
    ``engaged`` [0/1]. Outputs ``engine_speed`` [rad/s], ``turbine_torque`` [N·m],
    ``torque_ratio`` [-] (1), ``shaft_power`` [W], ``turbine_torque_limit`` [N·m].
    """

    def out(t, x, u, p):
        return coupling_output(x, u, ())

    ins = ("engine_torque", "torque_max", "turbine_speed", "engaged")
    return block(name, ins, ("engine_speed", "turbine_torque", "torque_ratio", "shaft_power",
                             "turbine_torque_limit"),
                 out, dt=dt, feedthrough={"engine_speed": ("turbine_speed",),
                                          "turbine_torque": ins, "torque_ratio": (),
                                          "shaft_power": ins, "turbine_torque_limit": ins},
                 kernel=Kernel("coupling_out", None, consts()))


def coupling_output(x, u, c) -> tuple[float, float, float, float, float]:
    """The outputs of :func:`rigid_coupling_block` from its inputs ``u`` (no state, no
    constants): the law written once, also compiled as is for the compiled pass
    (:mod:`powertrain.kernels`)."""
    t_eng, t_max, w, engaged = u[0], u[1], pmax(u[2], 0.0), u[3] > 0.5
    if not engaged:
        return (w, 0.0, 1.0, 0.0, 0.0)
    return (w, t_eng, 1.0, t_eng * w, t_max)
