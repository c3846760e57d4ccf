"""The FMU contract: port names, units and descriptions (the port names are the API).

One table, read by the vehicle API (``step`` inputs and outputs) and by the FMU adapter
(model description with units). See ``shared/DESIGN.md``, "FMU contract".
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

from .terrain.rut_outputs import (
    RUT_BAND_STATIONS,
    RUT_PROFILE_SPACING,
    RUT_PROFILE_STATIONS,
    RUT_WIDTH_SHARE,
    station_distance,
)


@dataclass(frozen=True)
class Port:
    """One input or output of the vehicle.

    Parameters
    ----------
    name : str
        Port name, snake_case with explicit side.
    unit : str
        SI unit symbol as declared in the model description ("1" for dimensionless).
    description : str
        What the signal is, with its sign convention.
    start : float
        Start value (inputs) or initial guess (outputs).
    """

    name: str
    unit: str
    description: str
    start: float = 0.0


INPUTS: tuple[Port, ...] = (
    Port("sprocket_torque_left", "N.m", "Drive torque on the left sprocket, positive forward"),
    Port("sprocket_torque_right", "N.m", "Drive torque on the right sprocket, positive forward"),
    Port("brake_torque_left", "N.m", "Brake torque magnitude on the left sprocket, >= 0"),
    Port("brake_torque_right", "N.m", "Brake torque magnitude on the right sprocket, >= 0"),
    Port("drawbar_force", "N", "Towing load at the hitch, positive rearward"),
)

_SIDES = ("left", "right")
#: road wheels per side of the generic ports (the built-in M113); a vehicle with another
#: station count has the ports of :func:`output_ports` (an FMU built for it, ``cosim fmu
#: build --vehicle FILE``)
BUILT_IN_STATIONS = 5


@cache  # the tables are immutable; the outputs ask for them every step
def wheel_load_ports(n_wheels: int) -> tuple[Port, ...]:
    """The road-wheel load outputs of a vehicle with ``n_wheels`` stations per side."""
    return tuple(
        Port(
            f"road_wheel_load_{side}_{i}",
            "N",
            f"Radial track-on-wheel contact force on {side} road wheel {i} (1 = front)",
        )
        for side in _SIDES
        for i in range(1, n_wheels + 1)
    )


@cache
def rut_profile_ports() -> tuple[Port, ...]:
    """The rut profile outputs: ``rut_profile_<side>_1 … _K`` (terrain/rut_outputs.py)."""
    k_last = RUT_PROFILE_STATIONS
    return tuple(
        Port(
            f"rut_profile_{side}_{k}",
            "m",
            f"Rut depth behind the {side} track, station {k} of {k_last}: "
            f"{station_distance(k):.3f} m behind its rearmost hub (idler or sprocket), along the "
            f"chassis heading; stations every {RUT_PROFILE_SPACING:.3f} m from "
            f"{station_distance(1):.3f} m (1) to {station_distance(k_last):.3f} m ({k_last}) "
            f"on the track's centre line, each the mean over the middle "
            f"{100 * RUT_WIDTH_SHARE:.0f} % of the track width; rut_depth_{side} is the "
            f"mean of stations 1-{RUT_BAND_STATIONS}",
        )
        for side in _SIDES
        for k in range(1, k_last + 1)
    )


def rut_profile_note() -> str:
    """One sentence on the rut profile's stations and frame, for the model description."""
    k = RUT_PROFILE_STATIONS
    return (f"rut_profile_left/right_1..{k} (FMI 3.0: arrays of {k}) are the rut depth [m] on "
            f"each track's centre line at {k} stations every {RUT_PROFILE_SPACING:.3f} m from "
            f"{station_distance(1):.3f} m to {station_distance(k):.3f} m behind its rearmost "
            f"hub along the chassis heading, each the mean over the middle "
            f"{100 * RUT_WIDTH_SHARE:.0f} % of the track width; rut_depth_left/right is their "
            f"mean over stations 1-{RUT_BAND_STATIONS}.")


@cache
def output_ports(n_wheels: int = BUILT_IN_STATIONS) -> tuple[Port, ...]:
    """Every output of a vehicle with ``n_wheels`` road wheels per side, in port order (only
    the wheel loads depend on the vehicle; every other port keeps its slot; the rut profile,
    its station count from data, comes last)."""
    return (
        Port("speed", "m/s", "Forward speed of the mass centre along the chassis heading"),
        Port("sprocket_speed_left", "rad/s", "Left sprocket angular speed, positive forward"),
        Port("sprocket_speed_right", "rad/s", "Right sprocket angular speed, positive forward"),
        Port("x", "m", "Chassis mass-centre position, world X (forward at start)"),
        Port("y", "m", "Chassis mass-centre position, world Y (left)"),
        Port("z", "m", "Chassis mass-centre position, world Z (up)"),
        Port("roll", "rad", "Chassis roll angle (Z-Y-X Tait-Bryan), positive right side down"),
        Port("pitch", "rad", "Chassis pitch angle (Z-Y-X Tait-Bryan), positive nose down"),
        Port("yaw", "rad", "Chassis yaw angle (Z-Y-X Tait-Bryan), positive to the left"),
        Port("yaw_rate", "rad/s", "Chassis yaw rate about world Z, positive to the left"),
        Port("vertical_acceleration", "m/s2", "Mass-centre acceleration along world Z"),
        Port("track_tension_left", "N", "Left track tension, mean over the free top span pins"),
        Port("track_tension_right", "N",
             "Right track tension, mean over the free top span pins"),
        Port("sinkage_left", "m", "Mean sinkage of the left links in soil contact"),
        Port("sinkage_right", "m", "Mean sinkage of the right links in soil contact"),
        Port("slip_left", "1", "Left track slip, 1 - ground speed / track speed"),
        Port("slip_right", "1", "Right track slip, 1 - ground speed / track speed"),
        *wheel_load_ports(n_wheels),
        Port("vehicle_mass", "kg", "Total vehicle mass as built from the data file"),
        Port("rut_depth_left", "m", "Mean rut depth behind the left track's rear contact"),
        Port("rut_depth_right", "m", "Mean rut depth behind the right track's rear contact"),
        *rut_profile_ports(),
    )


@cache
def output_names(n_wheels: int = BUILT_IN_STATIONS) -> tuple[str, ...]:
    """Names of :func:`output_ports`, in order."""
    return tuple(p.name for p in output_ports(n_wheels))


@dataclass(frozen=True)
class RutSlots:
    """Where the rut outputs sit in a vector of :func:`output_names` (both fidelities).

    Attributes
    ----------
    depth : tuple of int
        Slots of ``rut_depth_left``, ``rut_depth_right``.
    profile : tuple of slice
        Slots of ``rut_profile_left_1 … _K``, ``rut_profile_right_1 … _K`` (contiguous, so a
        slice of a vector is a view the compiled profile fills in place).
    """

    depth: tuple[int, int]
    profile: tuple[slice, slice]


def rut_slots(names: tuple[str, ...]) -> RutSlots:
    """The :class:`RutSlots` of the output vector ``names``."""
    k = RUT_PROFILE_STATIONS
    starts = [names.index(f"rut_profile_{side}_1") for side in _SIDES]
    profile = tuple(slice(s, s + k) for s in starts)
    for side, sl in zip(_SIDES, profile, strict=True):
        assert names[sl] == tuple(f"rut_profile_{side}_{i}" for i in range(1, k + 1))
    return RutSlots(depth=(names.index("rut_depth_left"), names.index("rut_depth_right")),
                    profile=profile)  # type: ignore[arg-type]


_WHEEL_LOADS = wheel_load_ports(BUILT_IN_STATIONS)
OUTPUTS: tuple[Port, ...] = output_ports(BUILT_IN_STATIONS)

INPUT_NAMES: tuple[str, ...] = tuple(p.name for p in INPUTS)
OUTPUT_NAMES: tuple[str, ...] = tuple(p.name for p in OUTPUTS)

#: Port -> the unit tools show it in (FMI 3.0 ``displayUnit``, see fmi_support.units);
#: ports not listed are shown in their unit.
DISPLAY_UNITS: dict[str, str] = {
    **{f"{kind}_torque_{side}": "kN.m" for kind in ("sprocket", "brake") for side in _SIDES},
    "speed": "km/h",
    **{f"sprocket_speed_{side}": "rpm" for side in _SIDES},
    "roll": "deg", "pitch": "deg", "yaw": "deg", "yaw_rate": "deg/s",
    **{f"track_tension_{side}": "kN" for side in _SIDES},
    **{f"sinkage_{side}": "mm" for side in _SIDES},
    **{f"rut_depth_{side}": "mm" for side in _SIDES},
    **{p.name: "mm" for p in rut_profile_ports()},
    **{p.name: "kN" for p in wheel_load_ports(8)},
    "vehicle_mass": "t",
}
