"""Diesel engine: full-load and friction characteristics, idle and maximum-speed governors,
Willans-line fuel rate.

Torque at throttle θ (fuel fraction) and speed ω, as in Chrono's map engine:
``T = θ · T_full(ω) + (1 − θ) · T_friction(ω)``. The governors bound θ: the maximum-speed
governor takes fuel away linearly from rated speed to high idle, the idle governor adds fuel
linearly below idle speed. The engine block has no state: its speed comes from the torque
converter (own inertia) or from the gears (inertia lumped into the sprocket, as in the paper).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import control as ct
import numpy as np

from .blocks import Kernel, Table, block, clip, consts, pmax, pmin, table_at, table_consts
from .data import RPM, DataFile


class SpeedPoint(NamedTuple):
    """What the engine can do at one speed, whatever the request (SI units).

    Attributes
    ----------
    fuel_min, fuel_max : float
        Fuel fractions the governors allow [-].
    friction : float
        Brake torque with no fuel [N·m] (negative).
    span : float
        Full-load minus friction torque [N·m]: what full fuel adds.
    """

    fuel_min: float
    fuel_max: float
    friction: float
    span: float


class EngineResponse(NamedTuple):
    """The engine's answer to a torque request at one speed (the engine block's outputs)."""

    torque: float       # brake torque [N·m]
    torque_max: float   # largest torque the governors allow [N·m]
    torque_min: float   # smallest [N·m]
    fuel_rate: float    # [kg/s]
    power: float        # brake power [W]


@dataclass(frozen=True)
class EngineMap:
    """The characteristics of a diesel engine (SI units inside).

    Attributes
    ----------
    full_load, friction : Table
        Brake torque [N·m] at full fuel and with no fuel vs speed [rad/s].
    idle_speed, idle_band : float
        Idle-governor set point and band [rad/s] over which it goes from no to full fuel.
    rated_speed, high_idle_speed : float
        Maximum-speed governor: full fuel up to rated speed, none at high idle [rad/s].
    inertia : float
        Rotating inertia of engine and converter pump [kg·m²].
    indicated_efficiency : float
        Willans-line efficiency [-]: fuel power = indicated power / efficiency.
    lower_heating_value : float
        Of the fuel [J/kg].
    """

    full_load: Table
    friction: Table
    idle_speed: float
    idle_band: float
    rated_speed: float
    high_idle_speed: float
    inertia: float
    indicated_efficiency: float
    lower_heating_value: float
    _packed: dict[bool, tuple[float, ...]] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # the constants as Python floats, with and without the idle governor
        object.__setattr__(self, "_packed", {flag: tuple(self.constants(flag).tolist())
                                             for flag in (True, False)})

    def constants(self, idle_governor: bool = True) -> np.ndarray:
        """The map as the constants the engine's law reads (:func:`speed_point`)."""
        return consts(self.idle_speed, self.idle_band, self.rated_speed, self.high_idle_speed,
                      self.indicated_efficiency, self.lower_heating_value,
                      1.0 if idle_governor else 0.0, table_consts(self.full_load),
                      table_consts(self.friction))

    @classmethod
    def load(cls, path: str | Path = "engine_6v53.toml") -> EngineMap:
        """Read an engine data file (see ``powertrain/data/engine_6v53.toml``)."""
        d = DataFile(path)
        n, t = d.table("full_load.speed_rpm", "full_load.torque_nm", lo=0.0)
        nf, tf = d.table("friction.speed_rpm", "friction.torque_nm", hi=0.0)
        if n[0] < 0 or nf[0] < 0:
            raise d.error("full_load.speed_rpm", "speeds must be >= 0 rpm")
        rated = d.positive("governor.rated_speed_rpm")
        high = d.positive("governor.high_idle_speed_rpm")
        if high <= rated:
            raise d.error("governor.high_idle_speed_rpm",
                          f"must exceed rated speed {rated:g} rpm, got {high:g}")
        idle = d.positive("governor.idle_speed_rpm")
        if idle >= rated:
            raise d.error("governor.idle_speed_rpm", "must be below rated speed")
        return cls(
            full_load=Table([v * RPM for v in n], t),
            friction=Table([v * RPM for v in nf], tf),
            idle_speed=idle * RPM,
            idle_band=d.positive("governor.idle_band_rpm") * RPM,
            rated_speed=rated * RPM,
            high_idle_speed=high * RPM,
            inertia=d.positive("inertia.rotating_kgm2"),
            indicated_efficiency=d.number("fuel.indicated_efficiency", lo=0.0, hi=1.0,
                                          lo_open=True),
            lower_heating_value=d.positive("fuel.lower_heating_value_j_per_kg"),
        )

    def at_speed(self, speed: float, idle_governor: bool = True) -> SpeedPoint:
        """Governor bounds and characteristic at ``speed`` [rad/s].

        ``idle_governor`` False: no idle governor (an engine lumped into the sprocket).
        """
        return SpeedPoint(*speed_point(self._packed[idle_governor], speed))

    def fuel_bounds(self, speed: float, idle_governor: bool = True) -> tuple[float, float]:
        """Smallest and largest fuel fraction the governors allow at ``speed`` [rad/s]."""
        point = self.at_speed(speed, idle_governor)
        return point.fuel_min, point.fuel_max

    def torque(self, speed: float, fuel: float) -> float:
        """Brake torque [N·m] at ``speed`` [rad/s] and fuel fraction ``fuel`` [-]."""
        point = self.at_speed(speed)
        return point.friction + fuel * point.span

    def fuel_rate(self, speed: float, fuel: float) -> float:
        """Fuel mass flow [kg/s]: indicated power over efficiency and heating value."""
        return fuel_rate_at(self._packed[True], self.at_speed(speed), speed, fuel)

    def respond(self, point: SpeedPoint, speed: float, request: float) -> EngineResponse:
        """The torque request met as far as the governors allow.

        Parameters
        ----------
        point : SpeedPoint
            :meth:`at_speed` of ``speed`` (computed once when asked several times per sample).
        speed : float
            Engine speed [rad/s].
        request : float
            Torque asked for at the crankshaft [N·m].
        """
        return EngineResponse(*response(self._packed[True], point, speed, request))

    @property
    def rated_power(self) -> float:
        """Brake power at rated speed and full fuel [W]."""
        return self.full_load(self.rated_speed) * self.rated_speed


def engine_block(emap: EngineMap, dt: float, *, idle_governor: bool = True,
                 name: str = "engine") -> ct.NonlinearIOSystem:
    """The engine as a block.

    Inputs ``engine_speed`` [rad/s], ``torque_request`` [N·m at the crankshaft]. Outputs
    ``engine_torque`` [N·m], ``torque_max`` / ``torque_min`` [N·m, what the governors allow at
    this speed], ``fuel_rate`` [kg/s], ``power`` [W].

    Parameters
    ----------
    emap : EngineMap
        Characteristics.
    dt : float
        Sample period [s].
    idle_governor : bool
        False for an engine lumped into the sprocket (paper variant): it has no speed of its
        own to govern at idle.
    name : str
        Block name.
    """

    c = emap.constants(idle_governor)
    c_py = tuple(c.tolist())  # Python floats for the Python pass, the array for the compiled
    memo: list = [math.nan, None]  # speed and its speed point

    def out(t, x, u, p):
        # The block runs twice per sample at the same speed (limits first, then the torque):
        # the speed-only part is kept for the second call.
        w = u[0]
        if w != memo[0]:
            memo[:] = (w, speed_point(c_py, w))
        return response(c_py, memo[1], w, u[1])

    ins = ("engine_speed", "torque_request")
    return block(name, ins, ("engine_torque", "torque_max", "torque_min", "fuel_rate", "power"),
                 out, dt=dt, feedthrough={"engine_torque": ins, "torque_max": ins[:1],
                                          "torque_min": ins[:1], "fuel_rate": ins,
                                          "power": ins},
                 kernel=Kernel("engine_out", None, c))


# The law, written once: over the constants c of EngineMap.constants (a tuple of floats in the
# Python pass, the same numbers as an array in the compiled one, powertrain.kernels): idle
# speed, idle band, rated speed, high-idle speed, indicated efficiency, lower heating value,
# idle governor (0/1), then the full-load and the friction table.
ENGINE_TABLES = 8
"""Index in the constants of the full-load table."""


def speed_point(c, speed: float) -> tuple[float, float, float, float]:
    """Fuel fractions the governors allow, friction torque and span [N·m] at ``speed``
    [rad/s] (:class:`SpeedPoint`)."""
    high, rated = c[4], c[3]
    hi = clip((high - speed) / (high - rated), 0.0, 1.0)
    lo = pmin(clip((c[1] - speed) / c[2], 0.0, 1.0), hi) if c[7] > 0.5 else 0.0
    o_friction = ENGINE_TABLES + 3 * int(c[ENGINE_TABLES])
    friction = table_at(c, o_friction, speed)
    return lo, hi, friction, table_at(c, ENGINE_TABLES, speed) - friction


def fuel_rate_at(c, point, speed: float, fuel: float) -> float:
    """Fuel mass flow [kg/s] at fuel fraction ``fuel`` (Willans line)."""
    indicated = fuel * point[3] * pmax(speed, 0.0)
    return indicated / (c[5] * c[6])


def response(c, point, speed: float, request: float) -> tuple[float, float, float, float,
                                                             float]:
    """The request [N·m] met as far as the governors allow at ``speed`` [rad/s], whose
    :func:`speed_point` is ``point``: the engine block's outputs (:class:`EngineResponse`)."""
    fuel_min, fuel_max, friction, span = point[0], point[1], point[2], point[3]
    fuel = clip((request - friction) / span, fuel_min, fuel_max) if span > 0 else fuel_min
    torque = friction + fuel * span
    return (torque, friction + fuel_max * span, friction + fuel_min * span,
            fuel_rate_at(c, point, speed, fuel), torque * speed)
