"""Gear set with final drive and controlled-differential kinematics, and its data.

The transmission output drives both sprockets through the differential, so the gearbox input
(turbine) speed is the mean sprocket speed times the overall ratio (gear × final drive), and
the total sprocket drive torque is the input torque times the ratio, less the mesh losses:
× η when the engine drives (input power > 0), ÷ η when the vehicle drives the engine (the
sprocket then has to supply the friction too). Power at the sprockets therefore never exceeds
power at the input. The drive-torque limit is the input limit through the same losses.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path

import control as ct

from .blocks import Kernel, block, consts
from .data import RPM, DataFile


@dataclass(frozen=True)
class GearSet:
    """Ratios, efficiency and shift schedule of an automatic transmission.

    Attributes
    ----------
    forward : tuple of float
        Forward gear ratios, first gear first [-].
    reverse : float
        Reverse gear ratio magnitude [-].
    final_drive : float
        Final-drive ratio [-], chosen for the sprocket it drives (:meth:`load`).
    efficiency : float
        Mechanical efficiency input → sprockets [-].
    up_no_load, up_full_load, down_no_load, down_full_load : float
        Input (turbine) speeds of the shift schedule [rad/s], linear in load between.
    shift_time : float
        Duration of a shift, torque interrupted [s].
    min_time_in_gear : float
        Dwell after a shift before the next automatic shift [s].
    """

    forward: tuple[float, ...]
    reverse: float
    final_drive: float
    efficiency: float
    up_no_load: float
    up_full_load: float
    down_no_load: float
    down_full_load: float
    shift_time: float
    min_time_in_gear: float

    @classmethod
    def load(cls, path: str | Path = "gearbox_tx100.toml", *, sprocket_radius: float,
             rated_speed: float) -> GearSet:
        """Read a gearbox data file; refuse a schedule that would hunt between gears.

        The final drive is not a number of the file: the file gives the top speed
        ``ratios.top_speed_kmh`` reached at the engine's rated speed in top gear, and the
        final drive follows from the radius of the sprocket being driven,
        ``i_f = ω_rated r / (v_top i_top)``.

        Parameters
        ----------
        path : str or Path
            Gearbox data file.
        sprocket_radius : float
            Effective chain radius N p / 2π of the driven vehicle's sprocket [m].
        rated_speed : float
            Rated (governed full-load) engine speed [rad/s].
        """
        d = DataFile(path)
        fwd = d.array("ratios.forward", lo=1e-6)
        if any(b >= a for a, b in pairwise(fwd)):
            raise d.error("ratios.forward", "must decrease from first to top gear")
        top_speed = d.positive("ratios.top_speed_kmh") / 3.6
        g = cls(
            forward=fwd,
            reverse=d.positive("ratios.reverse"),
            final_drive=rated_speed * sprocket_radius / (top_speed * fwd[-1]),
            efficiency=d.number("ratios.efficiency", lo=0.0, hi=1.0, lo_open=True),
            up_no_load=d.positive("shift.upshift_speed_rpm_no_load") * RPM,
            up_full_load=d.positive("shift.upshift_speed_rpm_full_load") * RPM,
            down_no_load=d.positive("shift.downshift_speed_rpm_no_load") * RPM,
            down_full_load=d.positive("shift.downshift_speed_rpm_full_load") * RPM,
            shift_time=d.positive("shift.shift_time_s"),
            min_time_in_gear=d.number("shift.min_time_in_gear_s", lo=0.0),
        )
        for load in (0.0, 1.0):
            up, down = g.upshift_speed(load), g.downshift_speed(load)
            for i in range(len(fwd) - 1):
                step = fwd[i + 1] / fwd[i]
                if up * step <= down:
                    raise d.error("shift", f"load {load:g}: an up-shift from gear {i + 1} at "
                                  f"{up / RPM:.0f} rpm lands at {up * step / RPM:.0f} rpm, not "
                                  f"above the down-shift speed {down / RPM:.0f} rpm (hunting)")
                if down / step >= up:
                    raise d.error("shift", f"load {load:g}: a down-shift to gear {i + 1} lands "
                                  f"above the up-shift speed (hunting)")
        return g

    def upshift_speed(self, load: float) -> float:
        """Input speed above which to shift up at ``load`` in [0, 1] [rad/s]."""
        return self.up_no_load + load * (self.up_full_load - self.up_no_load)

    def downshift_speed(self, load: float) -> float:
        """Input speed below which to shift down at ``load`` in [0, 1] [rad/s]."""
        return self.down_no_load + load * (self.down_full_load - self.down_no_load)

    def overall_ratio(self, gear: int) -> float:
        """Signed overall ratio (gear × final drive) of gear −1 (reverse), 0 (neutral), 1…n."""
        if gear == 0:
            return 0.0
        if gear < 0:
            return -self.reverse * self.final_drive
        return self.forward[gear - 1] * self.final_drive


def gearbox_block(gears: GearSet, dt: float, name: str = "gearbox") -> ct.NonlinearIOSystem:
    """Gear set + final drive + differential kinematics, as a block.

    Inputs ``sprocket_speed_left``, ``sprocket_speed_right`` [rad/s], ``ratio`` [-, signed
    overall], ``input_torque``, ``input_torque_limit`` [N·m]. Outputs ``input_speed``
    [rad/s], ``drive_torque`` [N·m, total of both sprockets], ``drive_torque_limit`` [N·m].
    """
    c = consts(gears.efficiency)
    c_py = tuple(c.tolist())  # Python floats for the Python pass, the array for the compiled

    def out(t, x, u, p):
        return gearbox_output(x, u, c_py)

    ins = ("sprocket_speed_left", "sprocket_speed_right", "ratio", "input_torque",
           "input_torque_limit")
    return block(name, ins, ("input_speed", "drive_torque", "drive_torque_limit"), out, dt=dt,
                 feedthrough={"input_speed": ins[:3], "drive_torque": ins[:4],
                              "drive_torque_limit": ("ratio", "input_torque_limit")},
                 kernel=Kernel("gearbox_out", None, c))


def gearbox_output(x, u, c) -> tuple[float, float, float]:
    """The outputs of :func:`gearbox_block` from its inputs ``u`` and constants ``c``
    (``c[1]``: the efficiency): the law written once, also compiled as is for the compiled
    pass (:mod:`powertrain.kernels`)."""
    eta = c[1]
    w_in = 0.5 * (u[0] + u[1]) * u[2]
    t_in = u[3]
    loss = eta if t_in * w_in >= 0.0 else 1.0 / eta
    # the largest forward-acting input torque meets the same mesh losses
    limit_loss = eta if w_in >= 0.0 else 1.0 / eta
    return (w_in, t_in * u[2] * loss, u[4] * abs(u[2]) * limit_loss)
