"""Torque converter with lock-up clutch; carries the engine-speed state.

Converter mode (speed ratio ν = ω_turbine / ω_pump in [0, 1]): pump torque
``T_p = (ω_p / K(ν))²`` with the capacity factor K, turbine torque ``T_t = TR(ν) · T_p``.
The turbine power ``TR ν T_p ω_p`` never exceeds the pump power since TR(ν)·ν ≤ 1 (checked
when the data are loaded). Overrun (ν > 1, the vehicle drives the engine) mirrors the
coupling: ``T_t = T_p = −(ω_t / K(1/ν))²``; across ν = 1 the torque is blended linearly over
a small band so that it changes sign continuously. Lock-up: pump and turbine turn together and
the engine torque passes through unchanged.

Engine speed J dω/dt = T_engine − T_pump is advanced each sample with a linearly implicit
Euler step in the pump load (the governor slopes are < 1 % of J/h, the explicit part is
stable). In lock-up the engine speed is the turbine speed; the engine inertia is then not
reflected to the sprocket (as in the paper, which lumps it there) — the energy change at
engagement is taken by the clutch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import control as ct
import numpy as np

from .blocks import Kernel, Table, block, consts, pmax, square, table_at, table_consts
from .data import RPM, DataFile
from .engine import EngineMap

#: Half-width of the speed-ratio band across ν = 1 in which drive and overrun torques are
#: blended (numerical regularisation of the sign change, not a physical datum).
OVERRUN_BLEND = 0.02
#: Pump speed [rad/s] below which the speed ratio is taken as 0 (engine stopped).
_W_MIN = 1e-3


@dataclass(frozen=True)
class ConverterMap:
    """Torque-converter characteristics.

    Attributes
    ----------
    capacity, torque_ratio : Table
        K [rad/s/√(N·m)] and TR [-] vs speed ratio [-].
    engage_ratio : float
        Speed ratio at or above which the lock-up clutch engages [-].
    engage_speed, release_speed : float
        Turbine speeds above which it may engage and below which it releases [rad/s].
    """

    capacity: Table
    torque_ratio: Table
    engage_ratio: float
    engage_speed: float
    release_speed: float
    _packed: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # as Python floats for :meth:`torques`, which reads no inertia and no step
        object.__setattr__(self, "_packed", tuple(self.constants(0.0, 0.0).tolist()))

    def constants(self, inertia: float, dt: float) -> np.ndarray:
        """The map, with the engine inertia [kg·m²] and the sample period [s], as the
        constants the converter's law reads (:func:`converter_torques`)."""
        return consts(inertia, dt, self.engage_ratio, self.engage_speed, self.release_speed,
                      OVERRUN_BLEND, _W_MIN, table_consts(self.capacity),
                      table_consts(self.torque_ratio))

    @classmethod
    def load(cls, path: str | Path = "torque_converter.toml") -> ConverterMap:
        """Read a converter data file (see ``powertrain/data/torque_converter.toml``)."""
        d = DataFile(path)
        nu, k = d.table("characteristic.speed_ratio", "characteristic.capacity_factor", lo=1e-6)
        nu2, tr = d.table("characteristic.speed_ratio", "characteristic.torque_ratio", lo=0.0)
        if nu[0] != 0.0 or nu[-1] != 1.0:
            raise d.error("characteristic.speed_ratio", "must run from 0 to 1")
        for v, r in zip(nu, tr, strict=True):
            if v * r > 1.0 + 1e-12:
                raise d.error("characteristic.torque_ratio",
                              f"TR·ν = {v * r:.3f} > 1 at ν = {v}: the converter would create "
                              "power")
        engage = d.number("lockup.engage_speed_ratio", lo=0.0, hi=1.0, lo_open=True)
        on = d.positive("lockup.engage_turbine_speed_rpm") * RPM
        off = d.positive("lockup.release_turbine_speed_rpm") * RPM
        if off >= on:
            raise d.error("lockup.release_turbine_speed_rpm", "must be below the engage speed")
        return cls(Table(nu, k), Table(nu2, tr), engage, on, off)

    def torques(self, w_pump: float, w_turbine: float) -> tuple[float, float, float]:
        """Pump torque, turbine torque [N·m] and torque ratio [-] in converter mode."""
        return converter_torques(self._packed, w_pump, w_turbine)


def converter_block(cmap: ConverterMap, emap: EngineMap, dt: float,
                    name: str = "converter") -> ct.NonlinearIOSystem:
    """Torque converter + lock-up + engine speed state, as a block.

    Inputs ``engine_torque``, ``torque_max`` [N·m], ``turbine_speed`` [rad/s], ``engaged``
    [0/1]. Outputs ``engine_speed`` [rad/s], ``turbine_torque`` [N·m], ``torque_ratio`` [-],
    ``locked`` [0/1], ``shaft_power`` [W, into the gearbox from the engine side], and
    ``turbine_torque_limit`` [N·m, the largest turbine torque this sample can give: the
    converter's at the present speeds, or the engine's maximum in lock-up].
    States ``engine_speed`` [rad/s] and ``locked`` [0/1, or −1 until the first engaged
    sample]. The run starts with the engine running at the speed the driveline gives it, as
    when a driver takes over a running vehicle: at the first engaged sample the engine turns
    at least as fast as the turbine, locked up when the turbine is above the engage speed.
    Before, a moving start engaged with the engine at idle and the converter, driven
    backwards, gave one sample of −2.3 kN·m at each sprocket.
    """
    c = cmap.constants(emap.inertia, dt)
    c_py = tuple(c.tolist())  # Python floats for the Python pass, the array for the compiled
    memo = [math.nan, math.nan, (0.0, 0.0, 0.0)]  # (ω_e, ω_t) -> torques: out runs 2-3×

    def torques(x, u) -> tuple[float, float, float]:  # :func:`torques_now`, kept
        w_e, w_t = start_speed(x, u, c_py)[0], u[2]
        if w_e != memo[0] or w_t != memo[1]:  # the same speeds, the same torques
            memo[:] = (w_e, w_t, converter_torques(c_py, w_e, w_t))
        return memo[2]

    def out(t, x, u, p):
        return converter_output(x, u, c_py, torques(x, u))

    def upd(t, x, u, p):
        return converter_update(x, u, c_py, torques(x, u))

    ins = ("engine_torque", "torque_max", "turbine_speed", "engaged")
    return block(name, ins, ("engine_speed", "turbine_torque", "torque_ratio", "locked",
                             "shaft_power", "turbine_torque_limit"),
                 out, updfcn=upd, states=("engine_speed", "locked"), dt=dt,
                 initial_state=(emap.idle_speed, -1.0),
                 feedthrough={"engine_speed": ("turbine_speed", "engaged"),
                              "turbine_torque": ins, "torque_ratio": ("turbine_speed", "engaged"),
                              "shaft_power": ins, "turbine_torque_limit": ins},
                 kernel=Kernel("converter_out", "converter_upd", c))


# The law, written once: over the state x, the inputs u and the constants c of
# ConverterMap.constants (a tuple of floats in the Python pass, the same numbers as an array in
# the compiled one, powertrain.kernels): inertia, dt, engage ratio, engage speed, release
# speed, overrun blend, w_min, then the capacity and the torque-ratio table. ``tq`` is
# torques_now(x, u, c), given by the caller (the Python pass keeps its last answer: out runs
# 2-3 times a sample).
CONVERTER_TABLES = 8
"""Index in the constants of the capacity table."""


def _torque_ratio_table(c) -> int:
    return CONVERTER_TABLES + 3 * int(c[CONVERTER_TABLES])


def converter_torques(c, w_pump: float, w_turbine: float) -> tuple[float, float, float]:
    """Pump torque, turbine torque [N·m] and torque ratio [-] in converter mode, at pump
    and turbine speeds [rad/s]."""
    o_cap, o_tr = CONVERTER_TABLES, _torque_ratio_table(c)
    blend = c[6]
    if w_pump < c[7]:
        return 0.0, 0.0, table_at(c, o_tr, 0.0)
    nu = w_turbine / w_pump
    if nu < 0.0:  # turbine turned backwards (vehicle rolling back in a forward gear)
        nu = 0.0
    if nu <= 1.0 - blend:
        tp = square(w_pump / table_at(c, o_cap, nu), c)
        tr = table_at(c, o_tr, nu)
        return tp, tr * tp, tr
    if nu >= 1.0 + blend:
        tp = -(square(w_turbine / table_at(c, o_cap, 1.0 / nu), c))
        return tp, tp, 1.0
    # blend across ν = 1 between the two ends of the band
    a, b = 1.0 - blend, 1.0 + blend
    tpa = square(w_pump / table_at(c, o_cap, a), c)
    tpb = -(square(w_pump * b / table_at(c, o_cap, 1.0 / b), c))
    s = (nu - a) / (b - a)
    tra = table_at(c, o_tr, a)
    tp = (1 - s) * tpa + s * tpb
    tt = (1 - s) * tra * tpa + s * tpb
    return tp, tt, (1 - s) * tra + s


def start_speed(x, u, c) -> tuple[float, bool]:
    """Engine speed [rad/s] and lock-up the state means: at the start, those of the
    driveline."""
    if x[1] < -0.5 and u[3] > 0.5:
        return pmax(x[0], u[2]), u[2] >= c[4]
    return x[0], x[1] > 0.5


def torques_now(x, u, c) -> tuple[float, float, float]:
    """:func:`converter_torques` at the engine speed of the state (:func:`start_speed`) and
    the turbine speed of the inputs, when the converter carries the torque (engaged, not
    locked up); zeros otherwise, which the law does not read."""
    w_e, locked = start_speed(x, u, c)
    if u[3] > 0.5 and not locked:
        return converter_torques(c, w_e, u[2])
    return (0.0, 0.0, 0.0)


def converter_output(x, u, c, tq) -> tuple[float, float, float, float, float, float]:
    """The outputs of :func:`converter_block`."""
    w_e, locked = start_speed(x, u, c)
    t_eng, t_max, w_t, engaged = u[0], u[1], u[2], u[3] > 0.5
    if locked and engaged:
        return (w_t, t_eng, 1.0, 1.0, t_eng * w_t, t_max)
    if not engaged:
        return (w_e, 0.0, table_at(c, _torque_ratio_table(c), 0.0), 0.0, 0.0, 0.0)
    tp, tt, tr = tq
    return (w_e, tt, tr, 0.0, tp * w_e, pmax(tt, 0.0))


def converter_update(x, u, c, tq) -> tuple[float, float]:
    """The next state of :func:`converter_block`: engine speed [rad/s] and lock-up."""
    inertia, dt = c[1], c[2]
    w_e, locked = start_speed(x, u, c)
    t_eng, w_t, engaged = u[0], u[2], u[3] > 0.5
    if x[1] < -0.5 and not engaged:  # still waiting for the first gear
        w_next = w_e + dt * t_eng / inertia
        return (pmax(w_next, 0.0), -1.0)
    if locked and engaged:
        still = w_t >= c[5]
        return (w_t, 1.0 if still else 0.0)
    tp = tq[0] if engaged else 0.0
    # linearly implicit in the pump load: dT_p/dω_e by a one-sided difference
    dw = pmax(1e-3 * w_e, 1e-3)
    dtp = ((converter_torques(c, w_e + dw, w_t)[0] - tp) / dw) if engaged else 0.0
    w_next = w_e + dt * (t_eng - tp) / (inertia + dt * pmax(dtp, 0.0))
    w_next = pmax(w_next, 0.0)
    engage = (engaged and w_t >= c[4]
              and w_t >= c[3] * pmax(w_next, c[7]))
    return (w_t, 1.0) if engage else (w_next, 0.0)
