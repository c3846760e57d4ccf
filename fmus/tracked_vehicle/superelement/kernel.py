"""Compiled equations of the super-element fidelity.

The vehicle is a small tree in relative coordinates: the chassis (6 DOF, with sprockets,
idlers and the track links off the ground lumped into it), ten road arms (each arm with its
wheel and its share of the links on the ground, one rotation about the chassis y axis) and one
"track drive" coordinate per side (the sprocket angle ψ; the belt moves at v_t = R_p ψ̇
relative to the hull). Each track is a force element:

- ground points on the belt's lower run: under each road wheel a link pressed by it, between
  neighbouring wheels a string in tension from wheel bottom to wheel bottom (Wong's NTVPM; or,
  as data chooses, a rigid chord with its points spread over it, ``gp_string``), and from the
  first and last wheel it runs up to the sprocket and idler (spans that touch the ground only
  on a rise: a ditch wall, a step); a point's position and velocity interpolate its two
  carriers (wheel centre or hull circle) and its force is shared between them with the same
  weights, so the lower run follows the wheels, not the hull's attitude. Bekker pressure (with
  the viscous term) along the ground normal from the sinkage; Janosi shear from the shear
  displacement j of each point, a state with dj/dt = v_slip − (|v_t|/X)·j: the track element
  under the point entered the contact X metres ahead, so at steady slip j = v_slip·X/|v_t|
  (Wong's j = i·X), and at standstill j integrates the slip (a parked vehicle holds on a
  slope); j restarts at 0 when the point leaves contact;
- belt tension from the envelope: the length of the convex hull of the sprocket, wheel and
  idler circles in the side plane, against its assembled length, through the tensioner and
  the track stretch in series; each circle on the hull is pulled by T(d_out − d_in);
- the compaction resistance of the soil at the entry of the run (Bekker, from the run's own
  sinkage), on the belt there;
- the drive torque, the regularised brake and the internal track resistance on ψ.

Equations of motion: M(q) u̇ = f(q, u) with u = (v_c world, ω_c body, θ̇[10], ψ̇[2]); M
assembled from per-body Jacobians, f from applied forces and velocity-product terms;
semi-implicit Euler with the brake's linear region taken implicitly.

State layout (one float64 vector, see the ``X_*`` offsets): r_c(3), q_c(4), v_c(3), ω_c(3),
θ(10), θ̇(10), ψ(2), ψ̇(2), the last accelerations (linear world, angular body), then the
shear displacements of the ground points.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numba import njit

from ..borrow import borrowed
from ..ports import INPUT_NAMES, OUTPUT_NAMES, rut_profile_ports
from ..rigid import apply_force, rotation_into
from ..soil._numba_cache import KERNEL_SOURCES
from ..soil._numba_cache import install as _install_stamped_cache
from ..soil.laws import janosi_shear_step, point_stresses, pressure_slope
from ..soil.link_force import FACING_MIN, MEMORY_WRITE_STEP
from ..soil.memory_law import memory_point_stresses, memory_pressure_slope
from ..soil.parameters import (
    F_COHESION,
    F_DAMPING,
    F_FIRM_DAMPING,
    F_FIRM_MU,
    F_FIRM_STIFFNESS,
    F_K_C,
    F_K_PHI,
    F_K_SHEAR,
    F_LAW,
    F_N,
    F_TAN_PHI,
    F_TOE_STIFFNESS,
    LAW_FIRM,
)
from ..terrain.kernel import ray_to_surface, soil_index_point
from ..terrain.memory_kernel import (
    M_CELL,
    M_INV_CELL,
    NO_TILE,
    GroundField,
    read_near,
    rut_profile,
    write_footprint,
)

# Recompile when the soil laws, the terrain kernel or the port table change, not only this
# file (the port slots are compiled in as constants); and the folder's other compiled files
# (stepping.py's one call links in this file's kernels, the reservation and the holder).
_install_stamped_cache(Path(__file__).parent,
                       (*KERNEL_SOURCES, "rigid.py", "ports.py", "holder.py", "borrow.py",
                        "superelement/kernel.py", "superelement/reservation.py"))

# The arm count n (2 per station, the vehicle's) sets the layout of the state, the
# coordinates u and the diagnostics; the kernel reads it from the model (``arm_mass``). The
# module constants below are those of the built-in five-station vehicle (the M113).
N_ARMS = 10
N_DOF = 18  # 6 chassis + 10 arms + 2 track drives

# State vector offsets (those after the arm angles depend on n: see the functions below).
X_R = 0
X_Q = 3
X_V = 7
X_W = 10
X_TH = 13


@njit(cache=True)
def x_thd(n):
    """State offset of the arm rates for ``n`` arms."""
    return X_TH + n


@njit(cache=True)
def x_psi(n):
    """State offset of the two track-drive angles."""
    return X_TH + 2 * n


@njit(cache=True)
def x_psid(n):
    """State offset of the two track-drive rates."""
    return X_TH + 2 * n + 2


@njit(cache=True)
def x_acc(n):
    """State offset of the last step's mass-centre acceleration, world [m/s^2]."""
    return X_TH + 2 * n + 4


@njit(cache=True)
def x_wdot(n):
    """State offset of its angular acceleration, body frame [rad/s^2]."""
    return X_TH + 2 * n + 7


@njit(cache=True)
def x_shear(n):
    """State offset of the shear displacements j[ground point, (long, lat)] [m]."""
    return X_TH + 2 * n + 10


@njit(cache=True)
def u_psi(n):
    """Coordinate index of the first track drive in u = (v_c, ω_c, θ̇[n], ψ̇[2])."""
    return 6 + n


X_THD = 23
X_PSI = 33
X_PSID = 35
X_ACC = 37
X_WDOT = 40
X_SHEAR = 43
N_STATE_BASE = 43


def state_size(n_points: int, n_arms: int = N_ARMS) -> int:
    """Length of the state vector for ``n_points`` track ground points and ``n_arms``."""
    return x_shear(n_arms) + 2 * n_points


class TreeModel(NamedTuple):
    """Every parameter of the super-element vehicle, as the compiled kernel reads it.

    Built once by :class:`~.model.SuperelementVehicle` from the vehicle data. Geometry is in
    the chassis frame, relative to the lumped mass centre (the chassis origin), at the design
    attitude; SI units.

    Lumped chassis (hull, sprockets, idlers and the track links off the ground): ``mass``
    [kg], principal ``inertia`` (3,) [kg·m²], ``gravity`` [m/s²], ``hitch`` point (3,) [m].

    Track drives and belts, per side: sprocket ``pitch_radius`` [m]; axial ``drive_inertia``
    (2,) of sprocket, belt and wheels [kg·m²]; sprocket and idler ``hubs`` (side, 0 sprocket /
    1 idler, 3) [m]; belt radii on sprocket, road wheel and idler ``belt_radius_sprocket``,
    ``belt_radius_wheel``, ``belt_radius_idler`` [m]; belt tension ``belt_tension0`` [N] at
    the assembled envelope length ``belt_length0`` (2,) [m], ``belt_stiffness`` (tensioner and
    track stretch in series) [N/m]; internal resistance f = ``resistance_at_rest`` +
    ``resistance_per_speed``·|v_t| [-, s/m] on the weight ``resistance_weight`` per track [N];
    brake regularisation speed ``brake_speed`` [rad/s].

    Ground contact: ``track_width`` (Bekker b) [m]; floor ``min_contact_distance`` of the
    contact distance X in the shear transport [m]; on firm ground, the pads' hysteresis time
    ``pad_relaxation_time`` [s].

    Road arms (``arm_*``, one row per arm, left front to rear then right): ``arm_pivot``
    (10, 3); pivot to the arm-and-wheel mass centre ``arm_com`` and to the wheel centre
    ``arm_wheel`` (10, 3) at θ = 0; ``arm_mass`` (10,) [kg]; principal ``arm_inertia`` about
    its mass centre, arm axes (10, 3) [kg·m²].

    Suspension: per arm, torsion bar ``bar_rate`` [N·m/rad], ``bar_damping`` [N·m·s/rad],
    ``bar_preload`` at θ = 0 (resisting jounce) [N·m] (n,); the same stops at every station,
    at ``jounce_angle`` (> 0) and ``rebound_angle`` (< 0) [rad] with
    ``jounce_stiffness``, ``rebound_stiffness`` [N·m/rad] and ``stop_damping`` while engaged
    [N·m·s/rad]; damper force ``damper_force`` (nt,) [N] against extension rate
    ``damper_speed`` (nt,) [m/s]. Per arm: ``has_damper`` (bool), the damper's end on the arm
    ``damper_arm`` (pivot-relative at θ = 0) and on the chassis ``damper_chassis`` (10, 3) [m].
    (Fields are few and scalars where they can be: each array costs ~0.08 µs to pass into
    compiled code on every call.)

    Ground points on the belt's lower run (``gp_*``, one row per point): ``gp_side`` (0 left,
    1 right); two carriers ``gp_carrier`` (n, 2) (arm index: its road wheel; −1: the hull, for
    the spans up to sprocket and idler) with weights ``gp_weight`` (n, 2) summing to 1;
    ground-face point ``gp_offset`` (n, 2, 3) on each carrier (from the wheel centre, or the
    lumped mass centre for the hull) [m]; contact distance from the front of the contact
    ``gp_contact_distance`` [m]; ground-face ``gp_area`` [m²]; ``gp_via_belt``: on the run
    between wheels (its lengthwise shear goes along the belt to the sprocket); ``gp_entry``:
    +1 first point of the run going forward, −1 going backward, 0 neither; ``gp_relief``:
    the point presses only soil deeper than the run's sinkage under its end wheel (the end
    spans and the end wheels' wraps, whose level soil the run's entry compaction stands for);
    ``gp_string``: the point lies on belt in tension between its two carriers, which deflects
    as a string in series with the soil (:func:`string_depth`: the end spans, and the wheel
    gaps of Wong's NTVPM belt; not a rigid chord's points, nor those rigid with one wheel).

    Drive end of each side (``end_*``, the span from the road wheel next to the sprocket up to
    it): ``end_arm`` that wheel's arm; ``end_sign`` +1 when the sprocket is ahead of the run;
    span tangent points ``end_sprocket`` on the sprocket (from the lumped mass centre) and
    ``end_wheel`` on the wheel (from its centre) (2, 3) [m].

    Belt circles of each side in envelope order (counter-clockwise in the (−x, z) plane):
    ``belt_kind`` (2, m) 0 sprocket, 1 idler, 2 road wheel, 3 support roller, with
    ``belt_ref`` (2, m) its arm or its row of ``roller_hubs`` (2·r, 3) (hull-fixed roller
    centres [m]); ``belt_radius_roller`` the belt's radius over a roller [m].

    Laid links (:func:`laid_link_bearing`): ``laid_link_length`` the length of the link the
    belt lays on a step edge, the track pitch [m].
    """

    mass: float
    inertia: np.ndarray
    gravity: float
    hitch: np.ndarray
    pitch_radius: float
    drive_inertia: np.ndarray
    hubs: np.ndarray
    belt_radius_sprocket: float
    belt_radius_wheel: float
    belt_radius_idler: float
    belt_tension0: float
    belt_length0: np.ndarray
    belt_stiffness: float
    resistance_at_rest: float
    resistance_per_speed: float
    resistance_weight: float
    brake_speed: float
    track_width: float
    min_contact_distance: float
    pad_relaxation_time: float
    arm_pivot: np.ndarray
    arm_com: np.ndarray
    arm_wheel: np.ndarray
    arm_mass: np.ndarray
    arm_inertia: np.ndarray
    bar_rate: float
    bar_damping: float
    bar_preload: float
    jounce_angle: float
    rebound_angle: float
    jounce_stiffness: float
    rebound_stiffness: float
    stop_damping: float
    has_damper: np.ndarray
    damper_arm: np.ndarray
    damper_chassis: np.ndarray
    damper_speed: np.ndarray
    damper_force: np.ndarray
    gp_side: np.ndarray
    gp_carrier: np.ndarray
    gp_weight: np.ndarray
    gp_offset: np.ndarray
    gp_contact_distance: np.ndarray
    gp_area: np.ndarray
    gp_via_belt: np.ndarray
    gp_entry: np.ndarray
    gp_relief: np.ndarray
    gp_string: np.ndarray
    end_arm: np.ndarray
    end_sign: np.ndarray
    end_sprocket: np.ndarray
    end_wheel: np.ndarray
    belt_kind: np.ndarray
    belt_ref: np.ndarray
    roller_hubs: np.ndarray
    belt_radius_roller: float
    laid_link_length: float


# The parameters cross into compiled code packed in two flat arrays (pack_model): numba
# unboxes every array of an argument on every call (~0.08 µs each; TreeModel has 33), two
# arrays cost ~0.2 µs. unpack_model rebuilds the NamedTuple from views, once per call. The
# shape of each field in the counts n arms, p ground points, d damper samples, m belt circles
# a side and r support rollers (both sides); "i": an integer or boolean array (as int64).
_PACKED_SHAPES = {
    "inertia": (3,), "hitch": (3,), "drive_inertia": (2,), "hubs": (2, 2, 3),
    "belt_length0": (2,), "arm_pivot": ("n", 3), "arm_com": ("n", 3), "arm_wheel": ("n", 3),
    "arm_mass": ("n",), "arm_inertia": ("n", 3), "bar_rate": ("n",), "bar_damping": ("n",),
    "bar_preload": ("n",), "has_damper": ("i", "n"), "damper_arm": ("n", 3),
    "damper_chassis": ("n", 3), "damper_speed": ("d",), "damper_force": ("d",),
    "gp_side": ("i", "p"), "gp_carrier": ("i", "p", 2), "gp_weight": ("p", 2),
    "gp_offset": ("p", 2, 3), "gp_contact_distance": ("p",), "gp_area": ("p",),
    "gp_via_belt": ("i", "p"), "gp_entry": ("p",), "gp_relief": ("i", "p"),
    "gp_string": ("i", "p"),
    "end_arm": ("i", 2), "end_sign": (2,),
    "end_sprocket": (2, 3), "end_wheel": (2, 3), "belt_kind": ("i", 2, "m"),
    "belt_ref": ("i", 2, "m"), "roller_hubs": ("r", 3),
}
"""Array fields of :class:`TreeModel` and their shapes; every other field is a float."""


def pack_model(model: TreeModel) -> tuple[np.ndarray, np.ndarray]:
    """The parameters as two flat arrays for the compiled kernel (:func:`unpack_model`).

    Float fields, scalar or array, go into the float64 array and integer or boolean arrays
    into the int64 array, in :class:`TreeModel`'s field order, C order within a field; the
    int64 array starts with the counts (n, p, d, m, r) of :data:`_PACKED_SHAPES`.

    Raises
    ------
    ValueError
        A field whose shape or kind is not the one :func:`unpack_model` reads.
    """
    counts = {"n": model.arm_mass.shape[0], "p": model.gp_side.shape[0],
              "d": model.damper_speed.shape[0], "m": model.belt_kind.shape[1],
              "r": model.roller_hubs.shape[0]}
    floats: list[np.ndarray] = []
    ints: list[np.ndarray] = [np.array([counts[c] for c in "npdmr"], dtype=np.int64)]
    for name in TreeModel._fields:
        value = np.asarray(getattr(model, name))
        spec = _PACKED_SHAPES.get(name, ())
        integer = bool(spec) and spec[0] == "i"
        shape = tuple(counts[d] if isinstance(d, str) else d for d in spec[integer:])
        if value.shape != shape or (value.dtype.kind in "biu") != integer:
            raise ValueError(f"TreeModel.{name}: shape {value.shape} ({value.dtype}), the "
                             f"kernel reads {shape} ({'integer' if integer else 'float'})")
        (ints if integer else floats).append(
            np.ascontiguousarray(value, dtype=np.int64 if integer else np.float64).ravel())
    return np.concatenate(floats), np.concatenate(ints)


# Typed up front: called with constant counts, numba would compile one specialisation per
# literal (11 of them); with these two the constants are plain int64 arguments.
@njit(["Tuple((float64[::1], int64))(float64[::1], int64, int64)",
       "Tuple((int64[::1], int64))(int64[::1], int64, int64)"], cache=True)
def _cut(buf, at, n):
    """``buf[at:at + n]`` (a view) and the next offset."""
    return buf[at:at + n], at + n


@njit(cache=True, inline="always")
def unpack_model(pf, pi):
    """The :class:`TreeModel` of :func:`pack_model`'s arrays, as views (no copy; built once
    per compiled call). Integer and boolean fields come back as int64 arrays (the kernel only
    tests them for zero)."""
    return _unpack_model_at(pf, pi)[0]


@njit(cache=True, inline="always")
def _unpack_model_at(pf, pi):
    """:func:`unpack_model` and the offsets in ``pf``, ``pi`` after the model."""
    n, p, d, m, r = pi[0], pi[1], pi[2], pi[3], pi[4]
    f = 0
    i = 5
    mass = pf[f]
    inertia, f = _cut(pf, f + 1, 3)
    gravity = pf[f]
    hitch, f = _cut(pf, f + 1, 3)
    pitch_radius = pf[f]
    drive_inertia, f = _cut(pf, f + 1, 2)
    hubs, f = _cut(pf, f, 12)
    belt_radius_sprocket, belt_radius_wheel, belt_radius_idler, belt_tension0 = (
        pf[f], pf[f + 1], pf[f + 2], pf[f + 3])
    belt_length0, f = _cut(pf, f + 4, 2)
    (belt_stiffness, resistance_at_rest, resistance_per_speed, resistance_weight,
     brake_speed, track_width, min_contact_distance, pad_relaxation_time) = (
        pf[f], pf[f + 1], pf[f + 2], pf[f + 3], pf[f + 4], pf[f + 5], pf[f + 6], pf[f + 7])
    f += 8
    arm_pivot, f = _cut(pf, f, 3 * n)
    arm_com, f = _cut(pf, f, 3 * n)
    arm_wheel, f = _cut(pf, f, 3 * n)
    arm_mass, f = _cut(pf, f, n)
    arm_inertia, f = _cut(pf, f, 3 * n)
    bar_rate, f = _cut(pf, f, n)
    bar_damping, f = _cut(pf, f, n)
    bar_preload, f = _cut(pf, f, n)
    jounce_angle, rebound_angle, jounce_stiffness, rebound_stiffness, stop_damping = (
        pf[f], pf[f + 1], pf[f + 2], pf[f + 3], pf[f + 4])
    f += 5
    has_damper, i = _cut(pi, i, n)
    damper_arm, f = _cut(pf, f, 3 * n)
    damper_chassis, f = _cut(pf, f, 3 * n)
    damper_speed, f = _cut(pf, f, d)
    damper_force, f = _cut(pf, f, d)
    gp_side, i = _cut(pi, i, p)
    gp_carrier, i = _cut(pi, i, 2 * p)
    gp_weight, f = _cut(pf, f, 2 * p)
    gp_offset, f = _cut(pf, f, 6 * p)
    gp_contact_distance, f = _cut(pf, f, p)
    gp_area, f = _cut(pf, f, p)
    gp_via_belt, i = _cut(pi, i, p)
    gp_entry, f = _cut(pf, f, p)
    gp_relief, i = _cut(pi, i, p)
    gp_string, i = _cut(pi, i, p)
    end_arm, i = _cut(pi, i, 2)
    end_sign, f = _cut(pf, f, 2)
    end_sprocket, f = _cut(pf, f, 6)
    end_wheel, f = _cut(pf, f, 6)
    belt_kind, i = _cut(pi, i, 2 * m)
    belt_ref, i = _cut(pi, i, 2 * m)
    roller_hubs, f = _cut(pf, f, 3 * r)
    belt_radius_roller, laid_link_length = pf[f], pf[f + 1]
    model = TreeModel(
        mass, inertia, gravity, hitch, pitch_radius, drive_inertia, hubs.reshape((2, 2, 3)),
        belt_radius_sprocket, belt_radius_wheel, belt_radius_idler, belt_tension0,
        belt_length0, belt_stiffness, resistance_at_rest, resistance_per_speed,
        resistance_weight, brake_speed, track_width, min_contact_distance,
        pad_relaxation_time, arm_pivot.reshape((n, 3)), arm_com.reshape((n, 3)),
        arm_wheel.reshape((n, 3)), arm_mass, arm_inertia.reshape((n, 3)), bar_rate,
        bar_damping, bar_preload, jounce_angle, rebound_angle, jounce_stiffness,
        rebound_stiffness, stop_damping, has_damper, damper_arm.reshape((n, 3)),
        damper_chassis.reshape((n, 3)), damper_speed, damper_force, gp_side,
        gp_carrier.reshape((p, 2)), gp_weight.reshape((p, 2)), gp_offset.reshape((p, 2, 3)),
        gp_contact_distance, gp_area, gp_via_belt, gp_entry, gp_relief, gp_string, end_arm,
        end_sign,
        end_sprocket.reshape((2, 3)), end_wheel.reshape((2, 3)), belt_kind.reshape((2, m)),
        belt_ref.reshape((2, m)), roller_hubs.reshape((r, 3)), belt_radius_roller,
        laid_link_length)
    return model, f + 2, i


@njit(cache=True)
def unpacked_model(pf, pi):
    """:func:`unpack_model` as a callable from Python (tests: the round trip)."""
    return unpack_model(pf, pi)


class Ground(NamedTuple):
    """What the kernel reads of the ground: the terrain kernel's arguments (``kind``,
    ``params``, ``grid``, ``grid_meta``, see :meth:`~..terrain.Terrain.kernel_args`), the soil
    ``patches`` and the ``soil_table`` rows (row 0: the default soil); the ground memory
    ``field`` (:class:`~..terrain.memory_kernel.GroundField`), read and written when
    ``memory`` is True (the paper's per-contact ground otherwise); ``top``, a height the
    surface nowhere reaches [m] (:meth:`~..terrain.Terrain.height_bound`; ``inf`` when the
    surface has none): a ground point above it cannot touch the ground."""

    kind: int
    params: np.ndarray
    grid: np.ndarray
    grid_meta: np.ndarray
    patches: np.ndarray
    soil_table: np.ndarray
    field: tuple
    memory: bool
    top: float


class Kinematics(NamedTuple):
    """Positions and velocities of one step's start, world frame unless named otherwise:
    chassis rotation ``R`` (body → world), mass centre ``rc``, velocity ``vc``, angular
    velocity ``wc`` (body) and ``Om`` (world), body axes ``ex``, ``ey``, ``ez``; per arm the
    wheel centre in the chassis frame ``wheel_ch`` and in the world ``wheel_w``, the pivot
    ``pivot_w``, the mass centre ``com_w`` and the wheel-centre velocity ``v_wheel`` (10, 3)."""

    R: np.ndarray
    rc: np.ndarray
    vc: np.ndarray
    wc: np.ndarray
    Om: np.ndarray
    ex: np.ndarray
    ey: np.ndarray
    ez: np.ndarray
    wheel_ch: np.ndarray
    wheel_w: np.ndarray
    pivot_w: np.ndarray
    com_w: np.ndarray
    v_wheel: np.ndarray


class Loads(NamedTuple):
    """What the stages add up, in place: mass matrix ``M`` (lower triangle) and generalised
    force ``f`` over u = (v_c, ω_c body, θ̇[10], ψ̇[2]); forces ``Fc`` and torques ``Tc``
    (world, about the mass centre) on the chassis; ``arm_F``, ``arm_T`` on each arm (world,
    about its mass centre); ``q_psi`` on each track drive coordinate and ``q_th`` on each arm
    coordinate (the suspension's)."""

    M: np.ndarray
    f: np.ndarray
    Fc: np.ndarray
    Tc: np.ndarray
    arm_F: np.ndarray
    arm_T: np.ndarray
    q_psi: np.ndarray
    q_th: np.ndarray


# Ports: the slots of the input and output vectors, found by name in ports.py (a port renamed
# or dropped there fails here at import instead of reading a neighbour's value).
def port_slot(names: tuple[str, ...], name: str) -> int:
    """Index of port ``name`` in ``names``; ``LookupError`` naming it when it is missing."""
    try:
        return names.index(name)
    except ValueError:
        raise LookupError(f"the super-element kernel reads port '{name}', which ports.py does "
                          f"not declare (ports: {', '.join(names)})") from None


def port_slots(names: tuple[str, ...], wanted: tuple[str, ...]) -> tuple[int, ...]:
    """:func:`port_slot` of each of ``wanted``."""
    return tuple(port_slot(names, n) for n in wanted)


SIDES = ("left", "right")
IN_TORQUE = port_slots(INPUT_NAMES, tuple(f"sprocket_torque_{s}" for s in SIDES))
IN_BRAKE = port_slots(INPUT_NAMES, tuple(f"brake_torque_{s}" for s in SIDES))
IN_DRAWBAR = port_slot(INPUT_NAMES, "drawbar_force")
OUT_SPEED = port_slot(OUTPUT_NAMES, "speed")
OUT_SPROCKET_SPEED = port_slots(OUTPUT_NAMES, tuple(f"sprocket_speed_{s}" for s in SIDES))
OUT_POSITION = port_slots(OUTPUT_NAMES, ("x", "y", "z"))
OUT_ANGLES = port_slots(OUTPUT_NAMES, ("roll", "pitch", "yaw"))
OUT_YAW_RATE = port_slot(OUTPUT_NAMES, "yaw_rate")
OUT_VERTICAL_ACC = port_slot(OUTPUT_NAMES, "vertical_acceleration")
OUT_TENSION = port_slots(OUTPUT_NAMES, tuple(f"track_tension_{s}" for s in SIDES))
OUT_SINKAGE = port_slots(OUTPUT_NAMES, tuple(f"sinkage_{s}" for s in SIDES))
OUT_SLIP = port_slots(OUTPUT_NAMES, tuple(f"slip_{s}" for s in SIDES))
# arm a = n_side s + i carries road wheel i + 1 (1 = front) of side s, output slot
# OUT_WHEEL_LOAD[0] + a: the ports after the wheel loads are the model's (MODEL_OUTPUTS)
OUT_WHEEL_LOAD = port_slots(OUTPUT_NAMES, tuple(f"road_wheel_load_{s}_{i}" for s in SIDES
                                                for i in range(1, N_ARMS // 2 + 1)))
OUT_WHEEL_LOAD0 = OUT_WHEEL_LOAD[0]
MODEL_OUTPUTS = ("vehicle_mass", "rut_depth_left", "rut_depth_right",
                 *(p.name for p in rut_profile_ports()))
"""Output ports the model fills itself (not kernel results; the rut from the ground memory)."""


def _check_ports_covered() -> None:
    """Every port in ports.py is read or written here, each slot once: a new port fails at
    import until it is wired."""
    inputs = (*IN_TORQUE, *IN_BRAKE, IN_DRAWBAR)
    outputs = (OUT_SPEED, *OUT_SPROCKET_SPEED, *OUT_POSITION, *OUT_ANGLES, OUT_YAW_RATE,
               OUT_VERTICAL_ACC, *OUT_TENSION, *OUT_SINKAGE, *OUT_SLIP, *OUT_WHEEL_LOAD,
               *port_slots(OUTPUT_NAMES, MODEL_OUTPUTS))
    for kind, slots, names in (("input", inputs, INPUT_NAMES),
                               ("output", outputs, OUTPUT_NAMES)):
        if sorted(slots) != list(range(len(names))):
            missing = [n for i, n in enumerate(names) if i not in slots]
            raise LookupError(f"ports.py declares {kind} ports the super-element kernel does "
                              f"not wire: {', '.join(missing)}")


_check_ports_covered()


# Per-step diagnostics D[...] written by the kernel (outputs of the last sub-step).
D_TENSION = 0  # 0..1 belt tension per side [N]
D_SINK_SUM = 2  # 2..3 sum of sinkage over points in contact
D_SINK_N = 4  # 4..5 number of points in contact
D_WHEEL_LOAD = 6  # 6..6+n-1 ground normal force carried by each wheel [N]
# after the n wheel loads, offsets d_*(n): total normal ground force, world z [N]; shear force
# along the heading per side [N]; deepest sinkage [m]; compaction resistance per side [N];
# total ground force on the vehicle, world [N]; its moment about the lumped mass centre,
# world [N m]; then the belt's force on each support roller [N] (side 0 first); then, per
# ground point, how much its string's deflection lengthened the belt's path [m] (d_path), and
# the last step's lengthwise ground force per side [N]: both read by the next step's tension,
# so they are not zeroed at the start of a step


@njit(cache=True)
def d_normal_sum(n):
    return 6 + n


@njit(cache=True)
def d_traction(n):
    return 7 + n


@njit(cache=True)
def d_penetration_max(n):
    return 9 + n


@njit(cache=True)
def d_compaction(n):
    return 10 + n


@njit(cache=True)
def d_ground_force(n):
    return 12 + n


@njit(cache=True)
def d_ground_moment(n):
    return 15 + n


@njit(cache=True)
def d_roller_load(n):
    return 18 + n


@njit(cache=True)
def d_path(n, r):
    """Offset of the ground points' path lengthening for ``n`` arms and ``r`` rollers."""
    return 18 + n + r


@njit(cache=True)
def d_laid(n, r, p):
    """Offset of the laid links (``LAID_SLOTS`` a side) for ``n`` arms, ``r`` rollers and
    ``p`` ground points."""
    return d_path(n, r) + p + 2


# A laid link's slots (kept across steps, in the state image with the diagnostics): laid (1)
# or not (0); its centre (x, y) and the height of its face z, world [m]; the heading (x, y)
# it was laid along; the sum of the depths of the points on it last step and this step [m];
# this step's least distance ahead of its centre of the side's wheel and run points [m];
# and the slope of the belt behind it, from the floor up to its rear end [-].
(LAID_ON, LAID_X, LAID_Y, LAID_Z, LAID_HX, LAID_HY, LAID_DEPTH_LAST, LAID_DEPTH,
 LAID_BEHIND, LAID_SLOPE) = range(10)
LAID_SLOTS = 10


def n_diagnostics(n_arms: int = N_ARMS, n_rollers_total: int = 0, n_points: int = 0) -> int:
    """Length of the diagnostics vector for ``n_arms``, ``n_rollers_total`` (both sides) and
    ``n_points`` ground points."""
    return d_roller_load(n_arms) + n_rollers_total + n_points + 2 + 2 * LAID_SLOTS


# those of the built-in vehicle (five stations a side, no rollers)
def _at_import(offset):
    """An offset function's value for the built-in vehicle, without compiling it at import
    (its Python form; with NUMBA_DISABLE_JIT the function is already that)."""
    return getattr(offset, "py_func", offset)(N_ARMS)


D_NORMAL_SUM = _at_import(d_normal_sum)
D_TRACTION = _at_import(d_traction)
D_PENETRATION_MAX = _at_import(d_penetration_max)
D_COMPACTION = _at_import(d_compaction)
D_GROUND_FORCE = _at_import(d_ground_force)
D_GROUND_MOMENT = _at_import(d_ground_moment)
N_D = _at_import(d_roller_load)  # n_diagnostics with no rollers

SLIP_FD_STEP = 1.0e-4  # slip-velocity step of the finite-difference shear derivative [m/s]
RESISTANCE_V_EPS = 0.05  # speed over which a resistance's direction turns at standstill [m/s]
# [chosen] facing u3·n over which a run chord goes from meeting an edge with its face (below) to
# lying on the ground face (above): cos 30° to cos 15°; on level ground a chord tilts by the
# arms' different deflections, a few degrees, and keeps the ground's frame
EDGE_FACING = (0.866, 0.966)
EDGE_FACING_INV = 1.0 / (EDGE_FACING[1] - EDGE_FACING[0])  # the blend's slope [1]
# A face rising ahead (its normal's share along the heading below -sin 30°) on which the belt
# lays a link (laid_link_lay); an unreachable distance for the laid links' least one [m].
LAID_FACE = -0.5
NO_CONTACT_FAR = 1.0e3
STRING_TOLERANCE = 2.0**-40  # a string point's soil depth to this share of its bracket
STRING_ITERATIONS = 40  # at most (Newton takes ~4, false position took ~9, bisection 40)


@njit(cache=True)
def rotation(q):
    """A(q), body -> world, of unit Euler parameters (the formulas of
    :func:`~..conventions.rotation_matrix`, compiled for one q)."""
    return rotation_into(q, np.empty((3, 3)))


@njit(cache=True)
def _tangent(cu, cv, ru, du, dv, rd):
    """Lower external tangent from circle (cu, cv, ru) to (du, dv, rd), circles on the left
    of the travel direction (counter-clockwise belt in the (u, v) = (−x, z) plane).
    Returns (angle of travel α, span length)."""
    lx = du - cu
    ly = dv - cv
    dist = math.sqrt(lx * lx + ly * ly)
    dr = rd - ru
    if dist <= abs(dr):
        return 0.0, -1.0  # one circle inside the other: no external tangent
    phi = math.atan2(ly, lx)
    alpha = phi - math.asin(dr / dist)
    return alpha, math.sqrt(dist * dist - dr * dr)


@njit(cache=True)
def _gift_wrap_envelope(cu, cv, rad, force_u, force_v):
    """:func:`belt_envelope` by gift wrapping, for any layout of the circles."""
    m = cu.shape[0]
    force_u[:] = 0.0
    force_v[:] = 0.0
    start = 0
    for i in range(1, m):  # gift wrapping starts at the lowest point, travelling +u
        if cv[i] - rad[i] < cv[start] - rad[start]:
            start = i
    two_pi = 2.0 * math.pi
    heading = 0.0
    cur = start
    length = 0.0
    first_heading = 0.0
    for step in range(m + 1):
        best = -1
        best_turn = two_pi + 1.0
        best_len = 0.0
        best_alpha = 0.0
        for j in range(m):
            if j == cur:
                continue
            alpha, span = _tangent(cu[cur], cv[cur], rad[cur], cu[j], cv[j], rad[j])
            if span < 0.0:
                continue
            turn = (alpha - heading) % two_pi
            if turn > two_pi - 1e-12:
                turn = 0.0
            if turn < best_turn - 1e-12 or (abs(turn - best_turn) <= 1e-12 and span > best_len):
                best, best_turn, best_len, best_alpha = j, turn, span, alpha
        if best < 0:
            return length
        if step == 0:
            first_heading = best_alpha
        else:
            length += rad[cur] * best_turn  # arc on the current circle
        du = math.cos(best_alpha)
        dv = math.sin(best_alpha)
        force_u[cur] += du
        force_v[cur] += dv
        force_u[best] -= du
        force_v[best] -= dv
        length += best_len
        heading = best_alpha
        cur = best
        if cur == start:
            length += rad[cur] * ((first_heading - heading) % two_pi)
            return length
    return length



@njit(cache=True)
def _ordered_envelope(cu, cv, rad, force_u, force_v):
    """:func:`belt_envelope` for circles met in index order (travelling counter-clockwise),
    some possibly inside the hull (a road wheel lifted off the belt): spans and arcs without
    the search. A circle where the belt would turn the wrong way is dropped until none is
    left; the result is then checked (every circle inside every span line). Returns -1.0 when
    the check fails, for the caller to fall back to gift wrapping."""
    m = cu.shape[0]
    return _ordered_envelope_into(cu, cv, rad, force_u, force_v, np.empty(m, dtype=np.int64),
                                  np.empty(m), np.empty(m), np.empty(m))


@njit(cache=True)
def _ordered_envelope_into(cu, cv, rad, force_u, force_v, act, du, dv, span):
    """:func:`_ordered_envelope` with its work arrays given (int64[m], float64[m] x 3)."""
    m = cu.shape[0]
    for i in range(m):
        act[i] = i
    n = m
    for _ in range(m):
        for q in range(n):
            i = act[q]
            j = act[(q + 1) % n]
            lx = cu[j] - cu[i]
            ly = cv[j] - cv[i]
            dist = math.sqrt(lx * lx + ly * ly)
            dr = rad[j] - rad[i]
            if dist <= abs(dr):
                return -1.0
            sb = dr / dist  # the tangent turns the centre line by -β, sin β = dr / dist
            cb = math.sqrt(1.0 - sb * sb)
            ex = lx / dist
            ey = ly / dist
            du[q] = ex * cb + ey * sb
            dv[q] = -ex * sb + ey * cb
            span[q] = dist * cb
        worst = -1
        worst_cross = -1e-12
        for q in range(n if n > 2 else 0):
            h = (q - 1) % n
            cross = du[h] * dv[q] - dv[h] * du[q]
            dot = du[h] * du[q] + dv[h] * dv[q]
            if cross < worst_cross and dot > 0.0:  # a right turn: the circle is inside
                worst = q
                worst_cross = cross
        if worst < 0:
            break
        for q in range(worst, n - 1):
            act[q] = act[q + 1]
        n -= 1
    # every circle inside every span line (the outward normal is on the right of travel)
    for q in range(n):
        i = act[q]
        nu = dv[q]
        nv = -du[q]
        line = nu * cu[i] + nv * cv[i] + rad[i]
        for k in range(m):
            if nu * cu[k] + nv * cv[k] + rad[k] > line + 1e-9:
                return -1.0
    length = 0.0
    force_u[:] = 0.0
    force_v[:] = 0.0
    for q in range(n):
        i = act[q]
        j = act[(q + 1) % n]
        h = (q - 1) % n
        turn = math.atan2(du[h] * dv[q] - dv[h] * du[q], du[h] * du[q] + dv[h] * dv[q])
        if turn < 0.0:
            turn += 2.0 * math.pi
        length += span[q] + rad[i] * turn
        force_u[i] += du[q]
        force_v[i] += dv[q]
        force_u[j] -= du[q]
        force_v[j] -= dv[q]
    return length


@njit(cache=True)
def belt_envelope(cu, cv, rad, force_u, force_v):
    """Length of the convex hull of circles and the unit-tension force on each circle.

    The usual layout (all circles on the hull, in index order) is taken directly; any other
    (a road wheel lifted inside the hull) by gift wrapping.

    Parameters
    ----------
    cu, cv, rad : float64[m]
        Circle centres in the side plane, u = −x (rearward), v = z [m], and belt radii [m].
    force_u, force_v : float64[m]
        Out: force on each circle per newton of tension, d_out − d_in (0 off the hull).

    Returns
    -------
    float
        Envelope length [m] (spans plus arcs).
    """
    length = _ordered_envelope(cu, cv, rad, force_u, force_v)
    if length < 0.0:
        length = _gift_wrap_envelope(cu, cv, rad, force_u, force_v)
    return length


@njit(cache=True, _nrt=False)  # no reference counts of the Scratch arrays it is given
def belt_envelope_into(cu, cv, rad, force_u, force_v, scratch):
    """:func:`belt_envelope` with the work arrays of :class:`Scratch` (no allocation)."""
    length = _ordered_envelope_into(cu, cv, rad, force_u, force_v, scratch.env_order,
                                    scratch.env_du, scratch.env_dv, scratch.env_span)
    if length < 0.0:
        length = _gift_wrap_envelope(cu, cv, rad, force_u, force_v)
    return length



# Small dense products as plain loops: numba sends ``@`` to BLAS, whose per-call overhead
# (~1 µs) dominates 3x3 algebra; these compile to a few dozen instructions.
@njit(cache=True)
def _mtv(m, v):
    out = np.empty(3)
    for i in range(3):
        out[i] = m[0, i] * v[0] + m[1, i] * v[1] + m[2, i] * v[2]
    return out


# 3-vectors as tuples in the per-arm loops: numba keeps tuples in registers, while every small
# array (and every array expression) is a heap allocation.
# Inlining: these small helpers are plain compiled functions, which LLVM inlines into their
# callers; numba's own inlining (inline="always") is kept for the stages and the unpacking,
# each called once and taking the NamedTuples (a call would count references of every array
# in them). numba inlines at the IR level and re-processes the whole caller at every inlined
# call site, so with every helper inlined the step took 199 s of CPU to compile cold (227 s
# in all; benchmarks/bench_compile.py --per-dispatcher), for no measured gain at run time.
@njit(cache=True)
def _tv(a, i):
    return (a[i], a[i + 1], a[i + 2])


@njit(cache=True)
def _tadd(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(cache=True)
def _tsub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True)
def _tsc(k, a):
    return (k * a[0], k * a[1], k * a[2])


@njit(cache=True)
def _tcross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True)
def _tmv(m, v):
    return (m[0, 0] * v[0] + m[0, 1] * v[1] + m[0, 2] * v[2],
            m[1, 0] * v[0] + m[1, 1] * v[1] + m[1, 2] * v[2],
            m[2, 0] * v[0] + m[2, 1] * v[1] + m[2, 2] * v[2])


@njit(cache=True)
def _tmtv(m, v):
    return (m[0, 0] * v[0] + m[1, 0] * v[1] + m[2, 0] * v[2],
            m[0, 1] * v[0] + m[1, 1] * v[1] + m[2, 1] * v[2],
            m[0, 2] * v[0] + m[1, 2] * v[1] + m[2, 2] * v[2])


@njit(cache=True)
def _dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def _troty(theta, v):
    c = math.cos(theta)
    s = math.sin(theta)
    return (c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2])


@njit(cache=True)
def _put(out, i, t):
    out[i, 0] = t[0]
    out[i, 1] = t[1]
    out[i, 2] = t[2]


@njit(cache=True)
def _push_arm(arm_F, arm_T, wheel_w, com_w, a, fx, fy, fz):
    """Add a force [N] acting at arm ``a``'s wheel centre (lever from the arm's mass
    centre)."""
    apply_force(a, wheel_w[a, 0] - com_w[a, 0], wheel_w[a, 1] - com_w[a, 1],
                wheel_w[a, 2] - com_w[a, 2], fx, fy, fz, arm_F, arm_T)




@njit(cache=True, inline="always")  # a call would pass (and count references of) model
def _belt_circles(s, wheel_ch, model, cu, cv, rad):
    """Belt circles of side ``s`` in the side plane (u = −x, v = z), in the order of
    ``model.belt_kind`` (``wheel_ch``: chassis-frame wheel centres of all arms)."""
    hubs, kinds, refs, rollers = model.hubs, model.belt_kind, model.belt_ref, model.roller_hubs
    for c in range(kinds.shape[1]):
        kind = kinds[s, c]
        ref = refs[s, c]
        if kind == 2:
            cu[c] = -wheel_ch[ref, 0]
            cv[c] = wheel_ch[ref, 2]
            rad[c] = model.belt_radius_wheel
        elif kind == 3:
            cu[c] = -rollers[ref, 0]
            cv[c] = rollers[ref, 2]
            rad[c] = model.belt_radius_roller
        else:
            cu[c] = -hubs[s, kind, 0]
            cv[c] = hubs[s, kind, 2]
            rad[c] = model.belt_radius_sprocket if kind == 0 else model.belt_radius_idler


@njit(cache=True)
def belt_length(s, theta, model):
    """Envelope length of side ``s`` [m] at the arm angles ``theta`` [rad] (all arms)."""
    n = model.arm_mass.shape[0]
    wheel_ch = np.zeros((n, 3))
    for a in range(n):
        _put(wheel_ch, a, _tadd(_tv(model.arm_pivot[a], 0),
                                _troty(theta[a], _tv(model.arm_wheel[a], 0))))
    m = model.belt_kind.shape[1]
    cu = np.zeros(m)
    cv = np.zeros(m)
    rad = np.zeros(m)
    _belt_circles(s, wheel_ch, model, cu, cv, rad)
    return belt_envelope(cu, cv, rad, np.zeros(m), np.zeros(m))


@njit(cache=True)
def _solve_spd(M, f):
    """Solve M u = f for symmetric positive-definite M by Cholesky, in place (M, f overwritten;
    the solution is returned in f)."""
    n = f.shape[0]
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d -= M[j, k] * M[j, k]
        d = math.sqrt(d)
        M[j, j] = d
        for i in range(j + 1, n):
            v = M[i, j]
            for k in range(j):
                v -= M[i, k] * M[j, k]
            M[i, j] = v / d
    for i in range(n):
        v = f[i]
        for k in range(i):
            v -= M[i, k] * f[k]
        f[i] = v / M[i, i]
    for i in range(n - 1, -1, -1):
        v = f[i]
        for k in range(i + 1, n):
            v -= M[k, i] * f[k]
        f[i] = v / M[i, i]
    return f


# ---------------------------------------------------------------------------- stages
# One step is a sequence of stages, each compiled into the step (inline) but the ground point
# loads, the largest, compiled on its own (LLVM's time grows faster than the code it is given;
# one call per step): arm kinematics, chassis loads, belt envelopes, ground point loads, belt
# tension, suspension, drive and brake, mass matrix, integration. They communicate through
# Kinematics (read) and Loads (added to in place).


class Scratch(NamedTuple):
    """Work arrays of the stages beside :class:`Kinematics` and :class:`Loads`, allocated
    once per compiled call (:func:`new_scratch`) and overwritten at every step: the end
    spans (:class:`EndSpans`); a ground point's slip-velocity Jacobians ``g_l``, ``g_lat``
    and their coordinate indices ``idx_l``, ``idx_lat`` (9); a side's belt circles ``cu``,
    ``cv``, ``rad`` (m) and per side their unit-tension forces ``fu``, ``fv`` (2, m), with the
    envelope's work arrays ``env_order``, ``env_du``, ``env_dv``, ``env_span`` (m); the
    coordinates' rates ``u`` (n + 8); the ground memory's last tile looked up ``tile`` (3, see
    :func:`~..terrain.memory_kernel.read_near`); per side the belt tension ``tension`` (2,
    from :func:`belt_envelopes`), per arm the run's sinkage under an end wheel
    ``end_depth`` (n; −1: not cast yet) and the ray that finds it ``end_ray`` (n, 6: origin,
    direction)."""

    spans: EndSpans
    g_l: np.ndarray
    g_lat: np.ndarray
    idx_l: np.ndarray
    idx_lat: np.ndarray
    cu: np.ndarray
    cv: np.ndarray
    rad: np.ndarray
    fu: np.ndarray
    fv: np.ndarray
    env_order: np.ndarray
    env_du: np.ndarray
    env_dv: np.ndarray
    env_span: np.ndarray
    u: np.ndarray
    tile: np.ndarray
    tension: np.ndarray
    end_depth: np.ndarray
    end_ray: np.ndarray


@njit(cache=True, inline="always")
def new_kinematics(n):
    """A :class:`Kinematics` for ``n`` arms to fill (:func:`arm_kinematics`)."""
    return Kinematics(np.empty((3, 3)), np.empty(3), np.empty(3), np.empty(3), np.empty(3),
                      np.empty(3), np.empty(3), np.empty(3), np.zeros((n, 3)),
                      np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)))


@njit(cache=True, inline="always")
def new_loads(n):
    """A :class:`Loads` for ``n`` arms to fill (:func:`chassis_loads` zeroes it)."""
    return Loads(np.zeros((n + 8, n + 8)), np.zeros(n + 8), np.zeros(3), np.zeros(3),
                 np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(2), np.zeros(n))


@njit(cache=True, inline="always")
def new_scratch(n, m):
    """A :class:`Scratch` for ``n`` arms and ``m`` belt circles a side."""
    spans = EndSpans(np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)),
                     np.zeros((2, 3)))
    return Scratch(spans, np.zeros(9), np.zeros(9), np.zeros(9, dtype=np.int64),
                   np.zeros(9, dtype=np.int64), np.zeros(m), np.zeros(m), np.zeros(m),
                   np.zeros((2, m)), np.zeros((2, m)), np.zeros(m, dtype=np.int64), np.zeros(m),
                   np.zeros(m), np.zeros(m), np.zeros(n + 8), np.zeros(3, dtype=np.int64),
                   np.zeros(2), np.zeros(n), np.zeros((n, 6)))


def work_size(n: int, m: int) -> tuple[int, int]:
    """Float and integer counts of :class:`Kinematics`, :class:`Loads` and :class:`Scratch`
    for ``n`` arms and ``m`` belt circles a side (:func:`pack_kernel`'s work arrays)."""
    nd = n + 8
    kinematics = 9 + 7 * 3 + 5 * 3 * n
    loads = nd * nd + nd + 3 + 3 + 2 * 3 * n + 2 + n
    scratch = 5 * 6 + 9 + 9 + 10 * m + nd + 2 + 7 * n
    return kinematics + loads + scratch, 9 + 9 + m + 3


@njit(cache=True, inline="always")
def _work_at(pf, pi, f, i, n, m):
    """The work arrays of :func:`work_size` as views of ``pf`` from ``f`` and ``pi`` from
    ``i``: (Kinematics, Loads, Scratch)."""
    nd = n + 8
    R, f = _cut(pf, f, 9)
    rc, f = _cut(pf, f, 3)
    vc, f = _cut(pf, f, 3)
    wc, f = _cut(pf, f, 3)
    Om, f = _cut(pf, f, 3)
    ex, f = _cut(pf, f, 3)
    ey, f = _cut(pf, f, 3)
    ez, f = _cut(pf, f, 3)
    wheel_ch, f = _cut(pf, f, 3 * n)
    wheel_w, f = _cut(pf, f, 3 * n)
    pivot_w, f = _cut(pf, f, 3 * n)
    com_w, f = _cut(pf, f, 3 * n)
    v_wheel, f = _cut(pf, f, 3 * n)
    kin = Kinematics(R.reshape((3, 3)), rc, vc, wc, Om, ex, ey, ez, wheel_ch.reshape((n, 3)),
                     wheel_w.reshape((n, 3)), pivot_w.reshape((n, 3)), com_w.reshape((n, 3)),
                     v_wheel.reshape((n, 3)))
    M, f = _cut(pf, f, nd * nd)
    fv_, f = _cut(pf, f, nd)
    Fc, f = _cut(pf, f, 3)
    Tc, f = _cut(pf, f, 3)
    arm_F, f = _cut(pf, f, 3 * n)
    arm_T, f = _cut(pf, f, 3 * n)
    q_psi, f = _cut(pf, f, 2)
    q_th, f = _cut(pf, f, n)
    loads = Loads(M.reshape((nd, nd)), fv_, Fc, Tc, arm_F.reshape((n, 3)),
                  arm_T.reshape((n, 3)), q_psi, q_th)
    e, f = _cut(pf, f, 6)
    sp_lever, f = _cut(pf, f, 6)
    v_sp, f = _cut(pf, f, 6)
    w_lever, f = _cut(pf, f, 6)
    w_rate, f = _cut(pf, f, 6)
    spans = EndSpans(e.reshape((2, 3)), sp_lever.reshape((2, 3)), v_sp.reshape((2, 3)),
                     w_lever.reshape((2, 3)), w_rate.reshape((2, 3)))
    g_l, f = _cut(pf, f, 9)
    g_lat, f = _cut(pf, f, 9)
    cu, f = _cut(pf, f, m)
    cv, f = _cut(pf, f, m)
    rad, f = _cut(pf, f, m)
    fu, f = _cut(pf, f, 2 * m)
    fv, f = _cut(pf, f, 2 * m)
    env_du, f = _cut(pf, f, m)
    env_dv, f = _cut(pf, f, m)
    env_span, f = _cut(pf, f, m)
    u, f = _cut(pf, f, nd)
    tension, f = _cut(pf, f, 2)
    end_depth, f = _cut(pf, f, n)
    end_ray, f = _cut(pf, f, 6 * n)
    idx_l, i = _cut(pi, i, 9)
    idx_lat, i = _cut(pi, i, 9)
    env_order, i = _cut(pi, i, m)
    tile, i = _cut(pi, i, 3)
    scratch = Scratch(spans, g_l, g_lat, idx_l, idx_lat, cu, cv, rad, fu.reshape((2, m)),
                      fv.reshape((2, m)), env_order,
                      env_du, env_dv, env_span, u, tile, tension, end_depth,
                      end_ray.reshape((n, 6)))
    return kin, loads, scratch


def pack_kernel(model: TreeModel, ground: Ground) -> tuple[np.ndarray, np.ndarray]:
    """What :func:`advance` reads and works in, as two flat arrays (:func:`unpack_kernel`).

    :func:`pack_model`'s arrays, then the ground's terrain and soil arrays (``params``,
    ``grid``, ``grid_meta``, ``patches``, ``soil_table``; their shapes and ``kind`` in the
    int64 array) and its ``top``, then room for the work arrays of :func:`work_size`,
    overwritten by every step. One pair per vehicle: the work arrays make it the vehicle's
    own. The ground memory's field stays apart (it grows and is restored).
    """
    floats, ints = pack_model(model)
    terrain = (ground.params, ground.grid, ground.grid_meta, ground.patches, ground.soil_table)
    for name, value, ndim in zip(("params", "grid", "grid_meta", "patches", "soil_table"),
                                 terrain, (1, 2, 1, 2, 2), strict=True):
        if value.ndim != ndim or value.dtype != np.float64:
            raise ValueError(f"Ground.{name}: {value.ndim}-d {value.dtype}, the kernel reads "
                             f"{ndim}-d float64")
    shapes = [ground.params.size, *ground.grid.shape, ground.grid_meta.size,
              *ground.patches.shape, *ground.soil_table.shape]
    n_work, i_work = work_size(model.arm_mass.shape[0], model.belt_kind.shape[1])
    return (np.concatenate([floats, *(np.ravel(a) for a in terrain), [float(ground.top)],
                            np.zeros(n_work)]),
            np.concatenate([ints, np.array([ground.kind, *shapes], dtype=np.int64),
                            np.zeros(i_work, dtype=np.int64)]))


@njit(cache=True, inline="always")
def unpack_kernel(pf, pi, field_fields, memory):
    """(TreeModel, Ground, Kinematics, Loads, Scratch) of :func:`pack_kernel`'s arrays and
    the ground memory's ``tuple(field)``, as views (built once per compiled call)."""
    model, f, i = _unpack_model_at(pf, pi)
    kind = pi[i]
    n_params, grid_r, grid_c, n_meta, patch_r, patch_c, soil_r, soil_c = (
        pi[i + 1], pi[i + 2], pi[i + 3], pi[i + 4], pi[i + 5], pi[i + 6], pi[i + 7], pi[i + 8])
    i += 9
    params, f = _cut(pf, f, n_params)
    grid, f = _cut(pf, f, grid_r * grid_c)
    grid_meta, f = _cut(pf, f, n_meta)
    patches, f = _cut(pf, f, patch_r * patch_c)
    soil_table, f = _cut(pf, f, soil_r * soil_c)
    ground = Ground(kind, params, grid.reshape((grid_r, grid_c)), grid_meta,
                    patches.reshape((patch_r, patch_c)), soil_table.reshape((soil_r, soil_c)),
                    GroundField(*field_fields), memory, pf[f])
    f += 1
    kin, loads, scratch = _work_at(pf, pi, f, i, model.arm_mass.shape[0],
                                   model.belt_kind.shape[1])
    return model, ground, kin, loads, scratch


@njit(cache=True)
def unpacked_kernel(pf, pi, field_fields, memory):
    """:func:`unpack_kernel`'s model and ground, callable from Python (tests)."""
    model, ground, _, _, _ = unpack_kernel(pf, pi, field_fields, memory)
    return model, ground


@njit(cache=True, inline="always")
def arm_kinematics(x, model, kin):
    """Chassis attitude and, per arm, wheel centre, pivot, mass centre and wheel-centre
    velocity at the state ``x``, into ``kin`` (every value overwritten)."""
    R, rc, vc, wc, Om = kin.R, kin.rc, kin.vc, kin.wc, kin.Om
    ex, ey, ez = kin.ex, kin.ey, kin.ez
    wheel_ch, wheel_w, pivot_w, com_w, v_wheel = kin.wheel_ch, kin.wheel_w, kin.pivot_w, \
        kin.com_w, kin.v_wheel
    rotation_into(x[X_Q:X_Q + 4], R)
    for i in range(3):
        rc[i] = x[X_R + i]
        vc[i] = x[X_V + i]
        wc[i] = x[X_W + i]
    for i in range(3):
        Om[i] = R[i, 0] * wc[0] + R[i, 1] * wc[1] + R[i, 2] * wc[2]
        ex[i] = R[i, 0]
        ey[i] = R[i, 1]
        ez[i] = R[i, 2]
    n = model.arm_mass.shape[0]
    xthd = x_thd(n)
    rct = (rc[0], rc[1], rc[2])
    vct = (vc[0], vc[1], vc[2])
    omt = (Om[0], Om[1], Om[2])
    eyt = (ey[0], ey[1], ey[2])
    # fields read once, outside the loops (each read of a tuple field is a reference count)
    arm_pivot, arm_wheel, arm_com = model.arm_pivot, model.arm_wheel, model.arm_com
    for a in range(n):
        th = x[X_TH + a]
        thd = x[xthd + a]
        pivot = _tv(arm_pivot[a], 0)
        wch = _tadd(pivot, _troty(th, _tv(arm_wheel[a], 0)))
        ww = _tadd(rct, _tmv(R, wch))
        pw = _tadd(rct, _tmv(R, pivot))
        cw = _tadd(pw, _tmv(R, _troty(th, _tv(arm_com[a], 0))))
        vw = _tadd(_tadd(vct, _tcross(omt, _tsub(ww, rct))),
                   _tsc(thd, _tcross(eyt, _tsub(ww, pw))))
        _put(wheel_ch, a, wch)
        _put(wheel_w, a, ww)
        _put(pivot_w, a, pw)
        _put(com_w, a, cw)
        _put(v_wheel, a, vw)


@njit(cache=True, inline="always")
def chassis_loads(inputs, model, kin, loads):
    """Start ``loads`` afresh (zeroed): the chassis's own mass and gyroscopic terms, gravity
    on chassis and arms, and the drawbar at the hitch (positive rearward)."""
    R, rc, wc, ex = kin.R, kin.rc, kin.wc, kin.ex
    M, f, Fc, Tc = loads.M, loads.f, loads.Fc, loads.Tc
    arm_F, arm_T = loads.arm_F, loads.arm_T
    M[:, :] = 0.0
    f[:] = 0.0
    Fc[:] = 0.0
    Tc[:] = 0.0
    arm_F[:, :] = 0.0
    arm_T[:, :] = 0.0
    loads.q_psi[:] = 0.0
    loads.q_th[:] = 0.0
    n = model.arm_mass.shape[0]
    g = model.gravity
    mc = model.mass
    Jc = model.inertia
    for i in range(3):
        M[i, i] += mc
        M[3 + i, 3 + i] += Jc[i]
    # tuples, not array expressions (the same operations, without temporaries): the
    # gyroscopic term, the drawbar at the hitch
    jw = (Jc[0] * wc[0], Jc[1] * wc[1], Jc[2] * wc[2])
    gyro = _tcross((wc[0], wc[1], wc[2]), jw)
    for i in range(3):
        f[3 + i] -= gyro[i]
    Fc[2] -= mc * g
    rct = (rc[0], rc[1], rc[2])
    hitch = _tadd(rct, _tmv(R, _tv(model.hitch, 0)))
    d = -inputs[IN_DRAWBAR]
    fd = (d * ex[0], d * ex[1], d * ex[2])
    for i in range(3):
        Fc[i] += fd[i]
    tq = _tcross(_tsub(hitch, rct), fd)
    for i in range(3):
        Tc[i] += tq[i]
    arm_mass = model.arm_mass
    for a in range(n):
        arm_F[a, 2] -= arm_mass[a] * g


class EndSpans(NamedTuple):
    """Per side, the span from the end road wheel to the sprocket (world axes): its direction
    ``e`` from the tangent point on the wheel to the one on the sprocket S, S's lever from the
    mass centre ``sp_lever`` and velocity ``v_sp``, the wheel centre's lever ``w_lever`` and
    its velocity per arm rate ``w_rate`` (ey × (W − pivot)), all (2, 3)."""

    e: np.ndarray
    sp_lever: np.ndarray
    v_sp: np.ndarray
    w_lever: np.ndarray
    w_rate: np.ndarray


@njit(cache=True, inline="always")
def end_spans(model, kin, spans):
    """:class:`EndSpans` of both sides at this step, into ``spans``."""
    R, rc, wheel_w, pivot_w = kin.R, kin.rc, kin.wheel_w, kin.pivot_w
    vct = (kin.vc[0], kin.vc[1], kin.vc[2])
    omt = (kin.Om[0], kin.Om[1], kin.Om[2])
    eyt = (kin.ey[0], kin.ey[1], kin.ey[2])
    e_end, sp_lever, v_sp = spans.e, spans.sp_lever, spans.v_sp
    w_lever, w_rate = spans.w_lever, spans.w_rate
    end_arm, end_sprocket, end_wheel = model.end_arm, model.end_sprocket, model.end_wheel
    for s in range(2):
        ae = end_arm[s]
        o_s = _tmv(R, _tv(end_sprocket[s], 0))
        o_w = _tmv(R, _tv(end_wheel[s], 0))
        v_s = _tadd(vct, _tcross(omt, o_s))
        rate = _tcross(eyt, _tsub(_tv(wheel_w[ae], 0), _tv(pivot_w[ae], 0)))
        for i in range(3):
            e_end[s, i] = rc[i] + o_s[i] - wheel_w[ae, i] - o_w[i]
            sp_lever[s, i] = o_s[i]
            v_sp[s, i] = v_s[i]
            w_lever[s, i] = wheel_w[ae, i] - rc[i]
            w_rate[s, i] = rate[i]
        en_ = math.sqrt(e_end[s, 0] ** 2 + e_end[s, 1] ** 2 + e_end[s, 2] ** 2)
        for i in range(3):
            e_end[s, i] /= en_


# --------------------------------------------------------------------------- chord contact
@njit(cache=True)
def chord_frame(ax, ay, az, bx, by, bz, ex, ey):
    """Tangent and face normal of the belt chord from carrier point b to carrier point a.

    The chord's tangent t is turned forward (t·e_x ≥ 0); its face normal u3 = t × e_y lies in
    the side plane and points out of the ground face into the belt, as a link's z' axis does
    in the detailed model: a chord that runs into a wall edge meets it along u3, so its
    penetration grows from zero as the edge crosses the chord (a vertical ray would find the
    whole wall height under the chord the moment the edge passes it).
    """
    tx, ty, tz = ax - bx, ay - by, az - bz
    if tx * ex[0] + ty * ex[1] + tz * ex[2] < 0.0:
        tx, ty, tz = -tx, -ty, -tz
    tn = math.sqrt(tx * tx + ty * ty + tz * tz)
    inv = 1.0 / tn  # one division a normalisation (three multiplications)
    tx, ty, tz = tx * inv, ty * inv, tz * inv
    ux, uy, uz = ty * ey[2] - tz * ey[1], tz * ey[0] - tx * ey[2], tx * ey[1] - ty * ey[0]
    inv = 1.0 / math.sqrt(ux * ux + uy * uy + uz * uz)
    return tx, ty, tz, ux * inv, uy * inv, uz * inv, tn


@njit(cache=True, _nrt=False)  # a call, not inlined into the step: a shorter compile
def belt_envelopes(model, kin, scratch, D):
    """Per side, the belt's envelope at this step: its tension [N] into ``scratch.tension``
    and each circle's force per newton of tension into ``scratch.fu``, ``scratch.fv``; read
    by the strings of :func:`ground_point_loads` and applied by :func:`belt_tension` (one
    envelope a side and step).

    The belt is one closed loop: where the ground deflects a span off the envelope (a wall
    edge pressing the end span or the run between two wheels), the path round the circles is
    longer than the envelope by the deflected strings' lengthening, and the tensioner and the
    pins answer for the whole belt. That lengthening is the last step's (``D`` from
    :func:`d_path`, written by :func:`ground_point_loads`): one internal step late, against
    contact times of tens of milliseconds. Without it the belt slackened whenever an edge
    lifted the first wheel into jounce (the envelope shortens): 3 kN on the shipped ditch's
    far wall against the detailed chain's 8-17 kN.
    """
    cu, cv, rad, fu, fv = scratch.cu, scratch.cv, scratch.rad, scratch.fu, scratch.fv
    tension, length0 = scratch.tension, model.belt_length0
    t0, k_belt = model.belt_tension0, model.belt_stiffness
    side = model.gp_side
    dp = d_path(model.arm_mass.shape[0], model.roller_hubs.shape[0])
    for s in range(2):
        _belt_circles(s, kin.wheel_ch, model, cu, cv, rad)
        length = belt_envelope_into(cu, cv, rad, fu[s], fv[s], scratch)
        for k in range(side.shape[0]):
            if side[k] == s:
                length += D[dp + k]
        tension[s] = max(t0 + k_belt * (length - length0[s]), 0.0)


# The soil laws and the terrain ray are numba-inlined (inline="always") into their own
# callers; called through these plain wrappers, each is compiled once here instead of once per
# call site inside the step (numba's IR inlining re-processes the whole caller at each site:
# the step's cold compile grew with every site). LLVM still inlines the small wrappers.
# These wrappers and the string's solver are compiled without numba's reference counting
# (_nrt=False, numba's flag for code that allocates nothing; an allocation in them would fail
# to compile): a call that takes an array otherwise counts a reference to it in and out, an
# atomic operation each, and the ground points make ~200 such calls a step (12 % of the
# step's time in NRT_incref/decref, perf on a straight run). The caller holds the arrays for
# the call's duration; the arithmetic is unchanged.
@njit(cache=True, _nrt=False)
def _point_stresses(row, b, depth, depth_rate, j_l, j_lat, v_long, v_lat):
    """:func:`~..soil.laws.point_stresses` without memory (z_max = 0)."""
    return point_stresses(row, b, depth, depth_rate, j_l, j_lat, v_long, v_lat, 0.0)


@njit(cache=True, _nrt=False)
def _memory_stresses(row, b, depth, depth_rate, rut, depth_prev, j_l, j_lat, v_long, v_lat):
    """:func:`~..soil.memory_law.memory_point_stresses`."""
    return memory_point_stresses(row, b, depth, depth_rate, rut, depth_prev, j_l, j_lat,
                                 v_long, v_lat)


@njit(cache=True, _nrt=False)
def _janosi_step(row, p, j_l, j_lat, dj):
    """:func:`~..soil.laws.janosi_shear_step`."""
    return janosi_shear_step(row, p, j_l, j_lat, dj)


@njit(cache=True, _nrt=False)
def _ray(px, py, pz, ux, uy, uz, kind, params, grid, grid_meta):
    """:func:`~..terrain.kernel.ray_to_surface`."""
    return ray_to_surface(px, py, pz, ux, uy, uz, kind, params, grid, grid_meta)


@njit(cache=True, _nrt=False)
def _end_wheel_depth(end_ray, c, kind, params, grid, grid_meta):
    """The run's sinkage under end wheel ``c`` along the ray ``end_ray[c]`` (origin,
    direction) [m], >= 0, from the undisturbed surface, as the span's (the soil ahead is the
    virgin's)."""
    ux3, uy3, uz3 = end_ray[c, 3], end_ray[c, 4], end_ray[c, 5]
    bottom = ray_to_surface(end_ray[c, 0], end_ray[c, 1], end_ray[c, 2], ux3, uy3, uz3, kind,
                            params, grid, grid_meta)
    return max(bottom[0] * (ux3 * bottom[4] + uy3 * bottom[5] + uz3 * bottom[6]), 0.0)


@njit(cache=True, _nrt=False)
def _law_pressure_slope(remember, row, b, depth, depth_rate, rate_slope, rut, depth_prev):
    """Soil pressure at a point [Pa] from the law the point uses (with or without memory),
    and its slope [Pa/m] along a path whose rate changes with the depth at ``rate_slope``
    [1/s] (``soil.laws.pressure_slope``; no law's pressure depends on the shear state or the
    slip, which are not computed)."""
    if remember:
        return memory_pressure_slope(row, b, depth, depth_rate, rate_slope, rut, depth_prev)
    return pressure_slope(row, b, depth, depth_rate, rate_slope, 0.0)


@njit(cache=True, _nrt=False)
def string_depth(remember, row, b, delta, delta_dot, rut, depth_prev, area, k_string,
                 k_taut, facing):
    """Soil depth under a belt point whose span deflects as a string (end span, wheel gap).

    The span from the hull circle to the end wheel is belt under tension T, not a rigid bar:
    a load F at a point a from one end and L − a from the other deflects it by
    y = F a (L − a) / (T L) along its face normal, like the link chain that wraps a wall edge.
    The soil and the string are in series: the straight span's penetration ``delta`` (along
    the surface normal) splits into the soil's depth d and the deflection, and the point's
    force balances both: area p(d) = (k_string + k_taut y²) y, y = (delta − d) / facing,
    k_string = T L / (a (L − a)). The belt is inextensible but for its tensioner and pins: the
    deflection lengthens the belt's path by y² L / (2 a (L − a)), which the belt stiffness K
    (tensioner and stretch in series) answers with that much more tension; ``k_taut`` =
    K L² / (2 a² (L − a)²) is the force it adds (a belt pressed by an edge grows taut). The
    other points' deflections come in through T (:func:`belt_envelopes`: the belt's path
    with every deflected string, of the last step, less this point's own).

    Solved on d over [rut, delta] to 2^-40 of the bracket. Where the balance is known to rise
    with d (no unloading rate, or one whose damping cannot outweigh the soil's and the
    string's stiffness: :func:`_string_rises`) its one root is found by :func:`_string_newton`
    (about three powers a point); elsewhere (a fast unloading, whose damping can make the
    balance fall and have more than one root) by :func:`_string_false_position`, the
    solver this one was before, which picks the same root as it did.

    Returns
    -------
    depth, depth_rate : float
        Soil depth along the surface normal [m] and its rate [m/s] (the straight span's
        rate in the same share as the depth).
    """
    base = rut if remember else 0.0
    lo = max(rut, 0.0) if remember else 0.0
    hi = delta
    if hi <= lo or (k_string <= 0.0 and k_taut <= 0.0):
        return delta, delta_dot
    rate_slope = delta_dot / (delta - base)
    g_lo, s_lo = _string_balance(remember, row, b, lo, delta, delta_dot, base, rate_slope,
                                 rut, depth_prev, area, k_string, k_taut, facing)
    if g_lo >= 0.0:  # the soil alone holds the string at its shallowest depth
        return lo, delta_dot * (lo - base) / (delta - base)
    # the first guess: the depth at which the soil's virgin curve (the firm law's line) alone
    # carries the undeflected string's force, a few per cent above the root where the soil
    # is the stiffer of the two
    firm = int(row[F_LAW]) == LAW_FIRM
    if firm:
        guess = lo + -g_lo / (area * row[F_FIRM_STIFFNESS])
        n_exp, damping = 1.0, row[F_FIRM_DAMPING]
    else:
        guess = lo + (-g_lo / (area * (row[F_K_C] / b + row[F_K_PHI]))) ** (1.0 / row[F_N])
        n_exp, damping = row[F_N], row[F_DAMPING]
    if _string_rises(remember, row, delta, delta_dot, base, g_lo, guess, area, k_string,
                     facing):
        # ... less the string's relief and the damping to first order: with the force F0 =
        # -g_lo, the string's slope s_lo (the balance's at lo, where the soil presses not)
        # and the damping's area C dδ̇/dd, area k d^n = F0 - (s_lo + area C dδ̇/dd) d gives
        # d = guess / (1 + c), c = (s_lo + area C dδ̇/dd) guess / (n F0) (exact for a line):
        # within a few 1e-3 of the root on a Bekker soil, two Newton steps from it
        c = (s_lo + area * damping * rate_slope) * (guess - lo) / (n_exp * -g_lo)
        start = lo + (guess - lo) / (1.0 + c) if c > -0.5 else guess
        d = _string_newton(remember, row, b, delta, delta_dot, base, rate_slope, rut,
                           depth_prev, area, k_string, k_taut, facing, lo, g_lo, start)
    else:
        d = _string_false_position(remember, row, b, delta, delta_dot, base, rate_slope,
                                   rut, depth_prev, area, k_string, k_taut, facing, lo, g_lo)
    return d, delta_dot * (d - base) / (delta - base)


@njit(cache=True, inline="always")
def _string_rises(remember, row, delta, delta_dot, base, g_lo, guess, area, k_string,
                  facing):
    """Whether the string's balance g(d) surely rises over its bracket (one root).

    g' = area (p_s' + C δ̇ / (delta − base)) + (k_string + 3 k_taut y²) / facing, with p_s the
    soil's static pressure (never falling in d) and C its damping; where the damped pressure
    is cut to 0, g' is the string's alone. So g rises when δ̇ >= 0, and when δ̇ < 0 if
    area C |δ̇| / (delta − base) stays below the string's k_string / facing plus a bound of
    area p_s' below. The bound is 0 but for the virgin curve without memory (n <= 1, no toe),
    whose slope n p_s / d falls with d: at most n p_s(delta) / delta >= n p_s(guess) / delta
    over the bracket, p_s(guess) = −g_lo / area (the guess's definition), when the guess lies
    in it; and for the firm law, whose slope is its stiffness.
    """
    if delta_dot >= 0.0:
        return True
    soil = 0.0
    if int(row[F_LAW]) == LAW_FIRM:
        soil = area * row[F_FIRM_STIFFNESS]
        damping = row[F_FIRM_DAMPING]
    else:
        damping = row[F_DAMPING]
        if not remember and row[F_N] <= 1.0 and row[F_TOE_STIFFNESS] <= 0.0 \
                and guess <= delta:
            soil = 0.5 * row[F_N] * -g_lo / delta  # with a margin of 2
    return area * damping * -delta_dot / (delta - base) < soil + k_string / facing


@njit(cache=True, inline="always")
def _string_newton(remember, row, b, delta, delta_dot, base, rate_slope, rut, depth_prev,
                   area, k_string, k_taut, facing, lo, g_lo, guess):
    """The one root of a rising string balance (:func:`string_depth`) [m].

    Newton's method with the law's analytic slope (``soil.laws.pressure_slope``) from
    ``guess``, kept in the bracket [lo, delta]: a step that would leave it is a false-position
    step (Illinois) instead, after the full depth has been evaluated. The root is taken to
    2^-40 of the bracket, as false position (and bisection before it) took it: a step below
    that ends the search, and so does one whose quadratic successor would be (a step's cube
    below that tolerance times the previous step's square, with a margin of 16).
    """
    hi = delta
    tol = (hi - lo) * STRING_TOLERANCE
    g_hi = math.inf  # g(delta) = area p(delta) >= 0, evaluated only when a step needs it
    d = guess if lo < guess < hi else hi
    last = 0  # which end moved last (+1 hi, -1 lo): Illinois halves the stale end's value
    step_prev = 0.0  # the last Newton step's length (0: the last step was not Newton's)
    inv_facing = 1.0 / facing
    for _ in range(STRING_ITERATIONS):
        g, slope = _string_balance_newton(remember, row, b, d, delta, base, rate_slope, rut,
                                          depth_prev, area, k_string, k_taut, inv_facing)
        if d >= delta and g <= 0.0:  # no soil pressure even at the full depth: no deflection
            return delta
        if g == 0.0:
            break
        lo, g_lo, hi, g_hi, last = _illinois_bracket(d, g, lo, g_lo, hi, g_hi, last)
        d_new = d - g / slope if slope > 0.0 else hi
        step = abs(d_new - d)
        if step <= tol:  # converged (a step within the tolerance may round onto an end)
            return min(max(d_new, lo), hi)
        if lo < d_new < hi:
            quadratic = step_prev > 0.0 and 16.0 * step * step * step <= tol * step_prev \
                * step_prev
            step_prev = step
        elif g_hi == math.inf:  # the full depth not yet evaluated: evaluate it
            d_new, quadratic, step_prev = delta, False, 0.0
        else:
            d_new = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
            quadratic, step_prev = False, 0.0
            if abs(d_new - d) <= tol:
                return d_new
        d = d_new
        if quadratic or hi - lo <= tol:
            break
    return d


@njit(cache=True, inline="always")
def _illinois_bracket(d, g, lo, g_lo, hi, g_hi, last):
    """The bracket [lo, hi] of a root with their balances after the balance g at d: d
    replaces the end of g's sign, and the end that stays a second time has its balance
    halved (the Illinois modification of false position). ``last``: +1 if hi moved last,
    -1 if lo did, 0 at the start; returned updated."""
    if g > 0.0:
        if last == 1:
            g_lo *= 0.5
        return lo, g_lo, d, g, 1
    if last == -1:
        g_hi *= 0.5
    return d, g, hi, g_hi, -1


@njit(cache=True, inline="always")
def _string_false_position(remember, row, b, delta, delta_dot, base, rate_slope, rut,
                           depth_prev, area, k_string, k_taut, facing, lo, g_lo):
    """A root of the string balance (:func:`string_depth`) by false position with the
    Illinois modification from the bracket [lo, delta] [m], to 2^-40 of it (the solver of
    every string point before :func:`_string_newton`, unchanged: the same root where the
    balance may have more than one)."""
    hi = delta
    tol = (hi - lo) * STRING_TOLERANCE
    g_hi = _string_balance(remember, row, b, hi, delta, delta_dot, base, rate_slope, rut,
                           depth_prev, area, k_string, k_taut, facing)[0]
    if g_hi <= 0.0:  # no soil pressure even at the full depth: the string does not deflect
        return delta
    d = lo
    last = 0  # which end moved last (+1 hi, -1 lo): Illinois halves the stale end's value
    for _ in range(STRING_ITERATIONS):
        d_prev = d
        d = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
        g = _string_balance(remember, row, b, d, delta, delta_dot, base, rate_slope, rut,
                            depth_prev, area, k_string, k_taut, facing)[0]
        lo, g_lo, hi, g_hi, last = _illinois_bracket(d, g, lo, g_lo, hi, g_hi, last)
        if g == 0.0 or abs(d - d_prev) <= tol or hi - lo <= tol:
            break
    return d


@njit(cache=True, inline="always")
def _string_balance(remember, row, b, d, delta, delta_dot, base, rate_slope, rut, depth_prev,
                    area, k_string, k_taut, facing):
    """Soil force less string force at soil depth d [N] (> 0: the soil pushes harder), and
    its derivative in d [N/m] (> 0)."""
    share = (d - base) / (delta - base)
    p, dp = _law_pressure_slope(remember, row, b, d, delta_dot * share, rate_slope, rut,
                                depth_prev)
    y = (delta - d) / facing
    ky = k_taut * y * y
    return area * p - (k_string + ky) * y, area * dp + (k_string + 3.0 * ky) / facing


@njit(cache=True, inline="always")
def _string_balance_newton(remember, row, b, d, delta, base, rate_slope, rut, depth_prev, area,
                           k_string, k_taut, inv_facing):
    """:func:`_string_balance` to rounding, with two multiplications where it divides: the
    rate rate_slope (d − base), the deflection (delta − d) / facing by 1 / facing (Newton's
    iterates; a root moves by rounding, far below the solver's tolerance)."""
    p, dp = _law_pressure_slope(remember, row, b, d, rate_slope * (d - base), rate_slope, rut,
                                depth_prev)
    y = (delta - d) * inv_facing
    ky = k_taut * y * y
    return area * p - (k_string + ky) * y, area * dp + (k_string + 3.0 * ky) * inv_facing


# compiled on its own (see "stages" above), with the step's error model (see advance), and
# without reference counting (it allocates nothing; see the soil-law wrappers above)
@njit(cache=True, error_model="numpy", _nrt=False)
def ground_point_loads(x, h, model, ground, kin, loads, D, scratch):
    """Pressure, shear and compaction of every ground point on the belt's lower run.

    Updates the shear displacements in ``x`` (implicitly), adds the forces to ``loads`` (on
    the carriers, the hull and, through the belt, the track drive) and the slip damping to
    its mass matrix, and the contact diagnostics to ``D``. The shear acts as a very stiff
    viscous element at low belt speed (j = v·X/|v_t|), so its slip-velocity derivative is
    taken implicitly (added to M), which keeps the step stable at standstill and on firm
    ground.
    """
    R, rc, vc, Om, ex, ey = kin.R, kin.rc, kin.vc, kin.Om, kin.ex, kin.ey
    wheel_w, pivot_w, com_w, v_wheel = kin.wheel_w, kin.pivot_w, kin.com_w, kin.v_wheel
    Fc, Tc, arm_F, arm_T, q_psi = loads.Fc, loads.Tc, loads.arm_F, loads.arm_T, loads.q_psi
    # the per-point fields once (each read of a tuple field costs a reference count)
    side, carrier, weight = model.gp_side, model.gp_carrier, model.gp_weight
    offset, contact_distance, point_area = model.gp_offset, model.gp_contact_distance, \
        model.gp_area
    on_run, run_entry, relief = model.gp_via_belt, model.gp_entry, model.gp_relief
    on_string = model.gp_string
    k_belt = model.belt_stiffness
    end_arm, end_sign = model.end_arm, model.end_sign
    pad_time, x_min = model.pad_relaxation_time, model.min_contact_distance
    kind, tparams, grid, gmeta = ground.kind, ground.params, ground.grid, ground.grid_meta
    patches, soil_table = ground.patches, ground.soil_table
    field, memory, top = ground.field, ground.memory, ground.top
    M = loads.M
    n = model.arm_mass.shape[0]
    xpsid, xshear, upsi = x_psid(n), x_shear(n), u_psi(n)
    dnormal, dtraction, dpen = d_normal_sum(n), d_traction(n), d_penetration_max(n)
    dcomp, dforce, dmoment = d_compaction(n), d_ground_force(n), d_ground_moment(n)
    v_t = (model.pitch_radius * x[xpsid], model.pitch_radius * x[xpsid + 1])
    b = model.track_width
    rp = model.pitch_radius
    # slip-velocity Jacobians of a point and their u indices (6.. : its arms and track drive)
    g_l, g_lat, idx_l, idx_lat = scratch.g_l, scratch.g_lat, scratch.idx_l, scratch.idx_lat
    for i in range(6):
        idx_l[i] = i
        idx_lat[i] = i
    spans = scratch.spans
    end_spans(model, kin, spans)
    # the ground memory's arrays, read with the last tile kept (neighbouring points share it)
    keys, slots, cells, inv_cell = field.keys, field.slots, field.cells, field.meta[M_INV_CELL]
    tile = scratch.tile
    tile[0] = NO_TILE
    e_end, sp_lever, v_sp = spans.e, spans.sp_lever, spans.v_sp
    tension = scratch.tension  # belt tension per side (belt_envelopes)
    dpath = d_path(n, model.roller_hubs.shape[0])  # each point's path lengthening
    # The tight side. The envelope's tension is the slack side's; the lengthwise ground force
    # F on the lower run reaches the sprocket through the belt, so the run's tension grows
    # by F from its front end to its rear (front or rear drive alike: driving forward, the
    # front span is slack and the rear span tight; braking, the other way round). Spread
    # along the run in proportion to the contact distance, from the last step's F.
    f_run0 = D[dpath + side.shape[0]]
    f_run1 = D[dpath + side.shape[0] + 1]
    run0 = run1 = 0.0  # each side's contact length [m]
    for k in range(side.shape[0]):
        if on_run[k]:
            if side[k] == 0:
                run0 = max(run0, contact_distance[k])
            else:
                run1 = max(run1, contact_distance[k])
    # the run's sinkage under each end wheel (its points first), cast only when a span or wrap
    # point of that wheel needs it (on level ground never: a point above the ground skips it)
    end_depth, end_ray = scratch.end_depth, scratch.end_ray
    end_depth[:] = 0.0
    w_lever, w_rate = spans.w_lever, spans.w_rate
    # the laid links (laid_link_bearing): last step's count of the points on each
    dl = d_laid(n, model.roller_hubs.shape[0], side.shape[0])
    p_link = model.laid_link_length
    hn_ = math.sqrt(ex[0] * ex[0] + ex[1] * ex[1])
    hx_, hy_ = ex[0] / hn_, ex[1] / hn_  # the heading in the ground plane
    front_x = front_y = front_z = 0.0  # the run's first point going forward, a side
    front_x1 = front_y1 = front_z1 = 0.0
    for s_ in range(2):
        la = dl + LAID_SLOTS * s_
        D[la + LAID_DEPTH_LAST] = D[la + LAID_DEPTH]
        D[la + LAID_DEPTH] = 0.0
        D[la + LAID_BEHIND] = NO_CONTACT_FAR
    # whether a point above the ground keeps its shear state: with the memory on soil that
    # deforms (firm-ground friction <= 0); found per point only where the table has both
    all_soft = no_soft = True
    for r in range(soil_table.shape[0]):
        if soil_table[r, F_FIRM_MU] <= 0.0:
            no_soft = False
        else:
            all_soft = False
    for k in range(side.shape[0]):
        s = side[k]
        own_path = D[dpath + k]  # this point's share of the last step's tension
        D[dpath + k] = 0.0
        js = xshear + 2 * k
        # The height first, with the operations of the loop below on the same values: a
        # point above the highest ground (Ground.top, with a margin) needs nothing else. The
        # ray along u3 (upward) could only meet the surface below it, a negative sinkage, and
        # the rut is never negative; the same outcome as below, without the search (most end-
        # span and wrap points on level ground). Without the memory the soil is not looked up.
        pz = 0.0
        for e in range(2):
            c = carrier[k, e]
            oz = R[2, 0] * offset[k, e, 0] + R[2, 1] * offset[k, e, 1] + R[2, 2] * offset[k, e, 2]
            pz += weight[k, e] * ((wheel_w[c, 2] if c >= 0 else rc[2]) + oz)
        if pz > top:
            if all_soft:
                keep = memory
            elif no_soft:
                keep = False
            else:  # the point's soil, from its (x, y) as below
                px = py = 0.0
                for e in range(2):
                    c = carrier[k, e]
                    w = weight[k, e]
                    o0, o1, o2 = offset[k, e, 0], offset[k, e, 1], offset[k, e, 2]
                    ox = R[0, 0] * o0 + R[0, 1] * o1 + R[0, 2] * o2
                    oy = R[1, 0] * o0 + R[1, 1] * o1 + R[1, 2] * o2
                    if c >= 0:
                        px += w * (wheel_w[c, 0] + ox)
                        py += w * (wheel_w[c, 1] + oy)
                    else:
                        px += w * (rc[0] + ox)
                        py += w * (rc[1] + oy)
                keep = memory and soil_table[soil_index_point(px, py, patches), F_FIRM_MU] <= 0.0
            if not keep:
                x[js] = 0.0
                x[js + 1] = 0.0
            continue
        area = point_area[k]
        # The point from its two carriers. Each carrier is a road wheel (the belt under a
        # free-spinning wheel moves with the wheel centre, less the belt speed) or a hull circle
        # (sprocket, idler: a hull point). The point and its velocity interpolate the two
        # carriers' (weights gp_weight), and its forces are shared with the same weights: the
        # virtual work matches.
        px = py = pz = 0.0  # ground-face point
        ax = ay = az = 0.0  # the two carrier points (the chord's ends), world: a (e = 0)
        bx = by = bz = 0.0  # and b (e = 1); scalars, not arrays (no allocation per point)
        ox0 = oy0 = oz0 = ox1 = oy1 = oz1 = 0.0  # each carrier's offset, world
        for e in range(2):
            c = carrier[k, e]
            w = weight[k, e]
            o0, o1, o2 = offset[k, e, 0], offset[k, e, 1], offset[k, e, 2]
            ox = R[0, 0] * o0 + R[0, 1] * o1 + R[0, 2] * o2
            oy = R[1, 0] * o0 + R[1, 1] * o1 + R[1, 2] * o2
            oz = R[2, 0] * o0 + R[2, 1] * o1 + R[2, 2] * o2
            if c >= 0:
                qx, qy, qz = wheel_w[c, 0] + ox, wheel_w[c, 1] + oy, wheel_w[c, 2] + oz
            else:
                qx, qy, qz = rc[0] + ox, rc[1] + oy, rc[2] + oz
            if e == 0:
                ax, ay, az = qx, qy, qz
                ox0, oy0, oz0 = ox, oy, oz
            else:
                bx, by, bz = qx, qy, qz
                ox1, oy1, oz1 = ox, oy, oz
            px += w * qx
            py += w * qy
            pz += w * qz
        vx = vy = vz = 0.0  # rolling velocity of the belt there (before the belt speed)
        rx = ry = rz = 0.0  # lever from the lumped mass centre of that velocity
        mx = my = mz = 0.0  # weighted wheel-centre offsets that turn with the hull
        hx = hy = hz = 0.0  # weighted hull-point offsets
        wh = 0.0  # the hull carriers' weight
        for e in range(2):
            c = carrier[k, e]
            w = weight[k, e]
            if e == 0:
                ox, oy, oz = ox0, oy0, oz0
            else:
                ox, oy, oz = ox1, oy1, oz1
            if c >= 0:
                vx += w * v_wheel[c, 0]
                vy += w * v_wheel[c, 1]
                vz += w * v_wheel[c, 2]
                rx += w * (wheel_w[c, 0] - rc[0])
                ry += w * (wheel_w[c, 1] - rc[1])
                rz += w * (wheel_w[c, 2] - rc[2])
                mx += w * ox
                my += w * oy
                mz += w * oz
            else:
                vx += w * (vc[0] + Om[1] * oz - Om[2] * oy)
                vy += w * (vc[1] + Om[2] * ox - Om[0] * oz)
                vz += w * (vc[2] + Om[0] * oy - Om[1] * ox)
                rx += w * ox
                ry += w * oy
                rz += w * oz
                hx += w * ox
                hy += w * oy
                hz += w * oz
                wh += w
        row = soil_table[soil_index_point(px, py, patches)]
        # Ground memory (not on firm ground): the soil under the point keeps its rut and the
        # largest depth it was loaded to (same point law as the detailed model's links).
        remember = memory and row[F_FIRM_MU] <= 0.0
        # The ground is sought along the chord's face normal u3, as a link's in the detailed
        # model; the sinkage is measured along the surface normal n (the soil law's and the
        # memory's depth).
        tx, ty, tz, ux3, uy3, uz3, chord = chord_frame(ax, ay, az, bx, by, bz, ex, ey)
        hit = _ray(px, py, pz, ux3, uy3, uz3, kind, tparams, grid, gmeta)
        nx, ny, nz = hit[4], hit[5], hit[6]
        facing = ux3 * nx + uy3 * ny + uz3 * nz
        delta = hit[0] * facing
        if facing < FACING_MIN:  # a face turned away from the surface cannot press it
            delta = -1.0
        gpx, gpy = hit[1], hit[2]  # where the point presses the soil
        if run_entry[k] > 0.0:
            if s == 0:
                front_x, front_y, front_z = px, py, pz
            else:
                front_x1, front_y1, front_z1 = px, py, pz
        la = dl + LAID_SLOTS * s
        on_link = False
        if D[la + LAID_ON] > 0.0:
            # A link laid on an edge lies there, fixed in the world, until the run has passed
            # it: a point over it and below its face bears on it, and it on the soil under it
            # over its whole face (shared by the points on it). It bridges the edge.
            u_link = ((px - D[la + LAID_X]) * D[la + LAID_HX]
                      + (py - D[la + LAID_Y]) * D[la + LAID_HY])
            if carrier[k, 0] >= 0 and carrier[k, 1] >= 0:  # the run and the wheels
                D[la + LAID_BEHIND] = min(D[la + LAID_BEHIND], u_link)
            # behind it, the belt that laid it, from the floor up to its rear end
            z_link = D[la + LAID_Z] + min(u_link + 0.5 * p_link, 0.0) * D[la + LAID_SLOPE]
            if u_link <= 0.5 * p_link and pz < z_link:
                on_link = True
                gpx, gpy = D[la + LAID_X], D[la + LAID_Y]
                # the face's normal: up on the link, up and back on the belt behind it
                slope = D[la + LAID_SLOPE] if u_link < -0.5 * p_link else 0.0
                nz = 1.0 / math.sqrt(1.0 + slope * slope)
                nx, ny = -slope * nz * D[la + LAID_HX], -slope * nz * D[la + LAID_HY]
                facing = 1.0
                delta = (z_link - pz) * nz
        rut = 0.0
        depth_prev = 0.0
        if remember:
            rut, depth_prev = read_near(keys, slots, cells, inv_cell, gpx, gpy, tile)
        if on_link and delta > rut:
            # The link is rigid: it sinks as deep as the deepest point on it presses, and its
            # face carries the load. Shared in proportion to the depth below the soil under
            # it (last step's sum): one point bearing takes the whole face, n at one depth
            # 1/n each.
            area = p_link * b * (delta - rut) / max(D[la + LAID_DEPTH_LAST], delta - rut)
            D[la + LAID_DEPTH] += delta - rut
        if relief[k] and not remember and delta > 0.0 and not on_link:
            # Without the ground memory the run's entry compaction resistance stands for the
            # soil pressed down ahead of (behind) the end wheel to the run's sinkage under it:
            # the span and the wrap press only what lies deeper (a wall, a step), not the
            # level soil again. (Not above the surface: a depth >= 0 taken off changes nothing
            # there.) With the memory they press the soil as it lies, as every point does:
            # what they compact ahead of the wheel is in the memory, and the entry's
            # compaction resistance counts only the soil below it (z_prev below). Taking the
            # wheel's own depth off there cancelled their bearing whenever the wheel sank:
            # a landing wheel bore on its one pressed link alone (9.8 cm ruts on the shipped
            # ditch against the detailed model's 5.1). A wheel's rim
            # (points_per_wheel_arc) presses the soil as it lies in both cases.
            c = carrier[k, 1]
            if end_depth[c] < 0.0:
                end_depth[c] = _end_wheel_depth(end_ray, c, kind, tparams, grid, gmeta)
            delta -= end_depth[c]
        if (not on_link and D[la + LAID_ON] == 0.0 and delta > rut
                and nx * hx_ + ny * hy_ < LAID_FACE):
            fx_, fy_, fz_ = (front_x, front_y, front_z) if s == 0 else (front_x1, front_y1,
                                                                       front_z1)
            laid_link_lay(D, la, gpx, gpy, hit[3], hx_, hy_, fx_, fy_, fz_, p_link, kind,
                          tparams, grid, gmeta)
        if delta <= rut:  # above the (deformed) surface
            if not remember:  # the paper's reset; with memory the shear state is held
                x[js] = 0.0
                x[js + 1] = 0.0
            continue
        if run_entry[k] != 0.0:
            # the ray for the run's sinkage under its end wheel's bottom (front or rear), along
            # u3, kept for the end points (end_depth -1: cast when one of them needs it)
            e = 0 if run_entry[k] > 0.0 else 1
            c = carrier[k, e]
            o0, o1, o2 = offset[k, e, 0], offset[k, e, 1], offset[k, e, 2]
            end_ray[c, 0] = wheel_w[c, 0] + R[0, 0] * o0 + R[0, 1] * o1 + R[0, 2] * o2
            end_ray[c, 1] = wheel_w[c, 1] + R[1, 0] * o0 + R[1, 1] * o1 + R[1, 2] * o2
            end_ray[c, 2] = wheel_w[c, 2] + R[2, 0] * o0 + R[2, 1] * o1 + R[2, 2] * o2
            end_ray[c, 3] = ux3
            end_ray[c, 4] = uy3
            end_ray[c, 5] = uz3
            end_depth[c] = -1.0
        # An end span or an end wheel's wrap is straight or wrapped belt under tension: its
        # face meets the ground, pressure along its face normal and shear along it, as on a
        # link of the detailed model.
        fnx, fny, fnz = ux3, uy3, uz3
        if on_run[k] or on_link:  # (a laid link: facing 1, the face's normal)
            # The run between the wheels: on a face nearly parallel to the chord the belt lies
            # on the ground (it conforms to it), so the pressure acts along the surface normal
            # and the shear in the ground plane along the heading; where the surface turns
            # steeply against the chord (a wall face, the fillet of its edge) the edge
            # presses the chord's face. Blended over EDGE_FACING (continuous in the pose).
            # (normalised by one division each and multiplications)
            w = min(max((facing - EDGE_FACING[0]) * EDGE_FACING_INV, 0.0), 1.0)
            en = ex[0] * nx + ex[1] * ny + ex[2] * nz
            gx_, gy_, gz_ = ex[0] - en * nx, ex[1] - en * ny, ex[2] - en * nz
            wg = w / math.sqrt(gx_ * gx_ + gy_ * gy_ + gz_ * gz_)
            tx, ty, tz = (wg * gx_ + (1.0 - w) * tx, wg * gy_ + (1.0 - w) * ty,
                          wg * gz_ + (1.0 - w) * tz)
            inv = 1.0 / math.sqrt(tx * tx + ty * ty + tz * tz)
            tx, ty, tz = tx * inv, ty * inv, tz * inv
            fnx, fny, fnz = (w * nx + (1.0 - w) * ux3, w * ny + (1.0 - w) * uy3,
                             w * nz + (1.0 - w) * uz3)
            inv = 1.0 / math.sqrt(fnx * fnx + fny * fny + fnz * fnz)
            fnx, fny, fnz = fnx * inv, fny * inv, fnz * inv
        lx, ly, lz = fny * tz - fnz * ty, fnz * tx - fnx * tz, fnx * ty - fny * tx
        # Sinkage rate from the point's full velocity (the wheel offsets turn with the hull, and
        # the normal force's moment about the wheel centres goes to the hull).
        vnx = vx + Om[1] * mz - Om[2] * my
        vny = vy + Om[2] * mx - Om[0] * mz
        vnz = vz + Om[0] * my - Om[1] * mx
        delta_dot = -(vnx * nx + vny * ny + vnz * nz)
        # Lengthwise slip. On the run between the wheels the belt rolls under free wheels, so
        # its lengthwise position is set by the belt path to the sprocket, not by the wheel
        # under it: belt material at the point moves along u (towards the sprocket end) at
        # (u - e)·v_W + e·v_S (W: the tangent point on the end wheel, S: on the sprocket, e: the
        # end span's direction), which is also how its shear reaches the vehicle (tension on
        # that path). Elsewhere (the end spans) the point's rolling velocity.
        via_belt = on_run[k]
        ae = end_arm[s]
        us = end_sign[s]
        dfx, dfy, dfz = us * tx - e_end[s, 0], us * ty - e_end[s, 1], us * tz - e_end[s, 2]
        if via_belt:
            v_u = (dfx * v_wheel[ae, 0] + dfy * v_wheel[ae, 1] + dfz * v_wheel[ae, 2]
                   + e_end[s, 0] * v_sp[s, 0] + e_end[s, 1] * v_sp[s, 1]
                   + e_end[s, 2] * v_sp[s, 2])
            v_long = us * v_u - v_t[s]
        else:
            v_long = vx * tx + vy * ty + vz * tz - v_t[s]
        v_lat = vx * lx + vy * ly + vz * lz
        # implicit update of the shear displacement (transport out of the contact at |v_t|)
        X = max(contact_distance[k], x_min)
        gain = h / (1.0 + h * abs(v_t[s]) / X)
        gain_h = gain / h
        j_l = (x[js] + h * v_long) * gain_h
        j_lat = (x[js + 1] + h * v_lat) * gain_h
        p_string = 0.0  # > 0: the soil's pressure at a string's root, from the string
        if on_string[k] and delta > (rut if remember else 0.0):
            # Belt between two carriers is on a string, in series with the soil: an end span
            # (from a hull circle) on a rise, and the run between two road wheels, whose
            # sag over the soil and the force an edge meets are set by the tension and the
            # span (Garber & Wong 1981). Points rigid with one wheel (the link it presses,
            # the wrap of an end wheel) have no string, nor a rigid chord's (gp_string).
            lam = weight[k, 1]  # along the span, from its first carrier to its second
            reach = lam * (1.0 - lam) * chord  # a (L - a) / L
            f_run, run = (f_run0, run0) if s == 0 else (f_run1, run1)
            share = min(contact_distance[k] / run, 1.0) if run > 0.0 else 0.0
            tight = max(-f_run, 0.0) + f_run * share
            k_string = (max(tension[s] - k_belt * own_path, 0.0) + tight) / reach
            k_taut = k_belt / (2.0 * reach * reach)
            depth, delta_dot = string_depth(remember, row, b, delta, delta_dot, rut,
                                            depth_prev, area, k_string, k_taut, facing)
            y = (delta - depth) / facing  # the string's deflection: the belt's path
            D[dpath + k] = y * y / (2.0 * reach)  # grows by y² L / (2 a (L − a))
            if not remember and 0.0 < depth < delta:
                # at the root (to the solver's 2^-40 of the span's penetration) the soil
                # carries the string's force: the pressure without the law's power again
                p_string = (k_string + k_taut * y * y) * y / area
            delta = depth
        # One finite difference for both directions: the shear laws are separable in them
        # (Janosi) or isotropic with a negligible cross term near pure slip (firm friction).
        dv = SLIP_FD_STEP
        # Janosi's shear (every law but the firm one, whose pressure does not depend on j
        # either) is taken after the pressure, at j and at the step, one exponential a
        # direction (soil.laws.janosi_shear_step): the law is called with j = 0 for p alone
        janosi = int(row[F_LAW]) != LAW_FIRM
        j_l0, j_lat0 = (0.0, 0.0) if janosi else (j_l, j_lat)
        if remember:
            p, tau_l, tau_lat, depth_new, rut_new = _memory_stresses(
                row, b, delta, delta_dot, rut, depth_prev, j_l0, j_lat0, v_long, v_lat)
            if depth_new > depth_prev + MEMORY_WRITE_STEP:  # loaded deeper: a stripe across
                hn = math.sqrt(tx * tx + ty * ty)  # the belt (the point moves over the soil)
                write_footprint(field, gpx, gpy, tx / hn, ty / hn,
                                0.5 * (p_link if on_link else field.meta[M_CELL]), 0.5 * b,
                                rut_new, depth_new, 0.0, 0.0, False)
                tile[0] = NO_TILE  # the write may have created tiles
            if p <= 0.0:
                continue  # parted: the shear state is held (the soil keeps its shear)
            if janosi:
                tau_l, tau_lat, tau_l2, tau_lat2 = _janosi_step(row, p, j_l, j_lat, gain * dv)
            else:
                st = _memory_stresses(row, b, delta, delta_dot, rut, depth_prev,
                                      j_l + gain * dv, j_lat + gain * dv, v_long + dv,
                                      v_lat + dv)
                tau_l2, tau_lat2 = st[1], st[2]
        else:
            if janosi and p_string > 0.0:
                p = p_string
            else:
                p, tau_l, tau_lat, _ = _point_stresses(
                    row, b, delta, delta_dot, j_l0, j_lat0, v_long, v_lat)
            if p <= 0.0:
                x[js] = 0.0
                x[js + 1] = 0.0
                continue
            if janosi:
                tau_l, tau_lat, tau_l2, tau_lat2 = _janosi_step(row, p, j_l, j_lat, gain * dv)
            else:
                st = _point_stresses(row, b, delta, delta_dot, j_l + gain * dv,
                                     j_lat + gain * dv, v_long + dv, v_lat + dv)
                tau_l2, tau_lat2 = st[1], st[2]
        c_l = max((tau_l - tau_l2) * (area / dv), 0.0)
        c_lat = max((tau_lat - tau_lat2) * (area / dv), 0.0)
        if row[F_FIRM_MU] > 0.0:
            # Firm ground (pads on a road): the pads' hysteresis, a Kelvin-Voigt damper on the
            # shear displacement's rate (zero in steady rolling, where j is steady), within
            # the Coulomb bound. Without it the hull's surge on the pads rings at ~10 Hz.
            tau_max = row[F_COHESION] + p * row[F_TAN_PHI]
            c_pad = tau_max / row[F_K_SHEAR] * pad_time
            tau_l = min(max(tau_l - c_pad * (j_l - x[js]) / h, -tau_max), tau_max)
            tau_lat = min(max(tau_lat - c_pad * (j_lat - x[js + 1]) / h, -tau_max), tau_max)
            c_l += c_pad * gain_h * area
            c_lat += c_pad * gain_h * area
        x[js] = j_l
        x[js + 1] = j_lat
        pa = p * area
        f_long = area * tau_l
        f_lat = area * tau_lat
        f_comp = 0.0
        entry = run_entry[k]
        if entry != 0.0:
            v_run = vx * tx + vy * ty + vz * tz
            if entry * v_run > 0.0:
                # Compaction resistance (Bekker): the level run has no inclined entry where
                # the soil is pressed down, so its work per metre of travel, b ∫p dz =
                # b k z^(n+1)/(n+1) at the run's sinkage, acts against the motion at its first
                # point. It is the rearward part of the pressure on that entry: a normal force,
                # carried by the wheels like the pressure (so the sprocket must pay for it).
                # With the ground memory only the soil's virgin part below its earlier depth
                # is compacted again (a second pass in the rut pays far less): the depth of
                # the soil the entry is about to reach (not its own last write).
                n_exp = row[F_N]
                k_soil = row[F_K_C] / b + row[F_K_PHI]
                z_prev = 0.0
                if remember:
                    ahead = 2.0 * field.meta[M_CELL] * (1.0 if v_run > 0.0 else -1.0)
                    hn = math.sqrt(tx * tx + ty * ty)
                    z_prev = min(read_near(keys, slots, cells, inv_cell,
                                           gpx + ahead * tx / hn,
                                           gpy + ahead * ty / hn, tile)[1], delta)
                # (0^(n+1) is 0: no power for virgin soil, the same value)
                z_prev_n1 = z_prev ** (n_exp + 1.0) if z_prev != 0.0 else 0.0
                r_c = b * k_soil * (delta ** (n_exp + 1.0) - z_prev_n1) / (n_exp + 1.0)
                f_comp = -r_c * math.tanh(v_run / RESISTANCE_V_EPS)
                D[dcomp + s] += r_c
        # carried by the two carriers: normal, sideways and (off the run) lengthwise shear
        f_in = (0.0 if via_belt else f_long) + f_comp
        fx = pa * fnx + f_in * tx + f_lat * lx
        fy = pa * fny + f_in * ty + f_lat * ly
        fz = pa * fnz + f_in * tz + f_lat * lz
        for e in range(2):
            c = carrier[k, e]
            w = weight[k, e]
            if c >= 0:
                _push_arm(arm_F, arm_T, wheel_w, com_w, c, w * fx, w * fy, w * fz)
                D[D_WHEEL_LOAD + c] += w * pa
        # hull: the hull carriers' share at their points, and the normal force's moment about
        # the wheel centres (through the weighted offsets m)
        Fc[0] += wh * fx
        Fc[1] += wh * fy
        Fc[2] += wh * fz
        Tc[0] += hy * fz - hz * fy + pa * (my * fnz - mz * fny)
        Tc[1] += hz * fx - hx * fz + pa * (mz * fnx - mx * fnz)
        Tc[2] += hx * fy - hy * fx + pa * (mx * fny - my * fnx)
        # the belt moves along t at -v_t relative to the hull: its share on ψ
        q_psi[s] -= rp * f_long
        if via_belt:
            # lengthwise shear along the belt path: end wheel and sprocket tangent point
            f_u = us * f_long
            _push_arm(arm_F, arm_T, wheel_w, com_w, ae, f_u * dfx, f_u * dfy, f_u * dfz)
            sx, sy, sz = f_u * e_end[s, 0], f_u * e_end[s, 1], f_u * e_end[s, 2]
            ox, oy, oz = sp_lever[s, 0], sp_lever[s, 1], sp_lever[s, 2]
            Fc[0] += sx
            Fc[1] += sy
            Fc[2] += sz
            Tc[0] += oy * sz - oz * sy
            Tc[1] += oz * sx - ox * sz
            Tc[2] += ox * sy - oy * sx
        # implicit slip damping: M += h c g g^T, g = d(slip velocity)/du
        g_l[0] = tx
        g_l[1] = ty
        g_l[2] = tz
        g_lat[0] = lx
        g_lat[1] = ly
        g_lat[2] = lz
        if via_belt:
            # d(v_long)/dω (body): us R^T [(W - rc) × (u - e) + (S - rc) × e]
            wx, wy, wz = w_lever[s, 0], w_lever[s, 1], w_lever[s, 2]
            cx = us * (wy * dfz - wz * dfy + oy * e_end[s, 2] - oz * e_end[s, 1])
            cy = us * (wz * dfx - wx * dfz + oz * e_end[s, 0] - ox * e_end[s, 2])
            cz = us * (wx * dfy - wy * dfx + ox * e_end[s, 1] - oy * e_end[s, 0])
            idx_l[6] = 6 + ae
            g_l[6] = us * (dfx * w_rate[s, 0] + dfy * w_rate[s, 1] + dfz * w_rate[s, 2])
            g_l[7] = 0.0
        else:
            cx = ry * tz - rz * ty
            cy = rz * tx - rx * tz
            cz = rx * ty - ry * tx
        for i in range(3):
            g_l[3 + i] = R[0, i] * cx + R[1, i] * cy + R[2, i] * cz
        clx = ry * lz - rz * ly
        cly = rz * lx - rx * lz
        clz = rx * ly - ry * lx
        for i in range(3):
            g_lat[3 + i] = R[0, i] * clx + R[1, i] * cly + R[2, i] * clz
        for e in range(2):
            c = carrier[k, e]
            w = weight[k, e]
            if c < 0:
                idx_lat[6 + e] = 0
                g_lat[6 + e] = 0.0
                if not via_belt:
                    idx_l[6 + e] = 0
                    g_l[6 + e] = 0.0
                continue
            # arm column: d(wheel-centre velocity)/dθ̇ = ey × (W − pivot)
            dxp = wheel_w[c, 0] - pivot_w[c, 0]
            dyp = wheel_w[c, 1] - pivot_w[c, 1]
            dzp = wheel_w[c, 2] - pivot_w[c, 2]
            ux_ = w * (ey[1] * dzp - ey[2] * dyp)
            uy_ = w * (ey[2] * dxp - ey[0] * dzp)
            uz_ = w * (ey[0] * dyp - ey[1] * dxp)
            idx_lat[6 + e] = 6 + c
            g_lat[6 + e] = ux_ * lx + uy_ * ly + uz_ * lz
            if not via_belt:
                idx_l[6 + e] = 6 + c
                g_l[6 + e] = ux_ * tx + uy_ * ty + uz_ * tz
        idx_l[8] = upsi + s
        idx_lat[8] = upsi + s
        g_l[8] = -rp
        g_lat[8] = 0.0
        hc_l = h * c_l
        hc_lat = h * c_lat
        # The lower triangle's terms in the order of a double loop over the nine entries (i,
        # then j; lengthwise, then sideways), without the terms that are zero: the chassis
        # rows 0-5 take only the chassis columns (an arm's or the drive's index is above 5,
        # and an index 0 stands for a hull carrier, whose entry is 0), and an entry i whose
        # product is 0 adds nothing to its row (M is summed from +0.0, so adding ±0.0
        # changes no bit). The same sums, bit for bit, in a third of the loop's work.
        for i in range(6):
            a_l = hc_l * g_l[i]
            a_lat = hc_lat * g_lat[i]
            for j in range(i + 1):  # both terms on the entry, then one store
                M[i, j] = (M[i, j] + a_l * g_l[j]) + a_lat * g_lat[j]
        # An entry i >= 6 with a product is an arm's or the drive's row (> 5): its chassis
        # columns j < 6 (index j) all lie in the lower triangle, without the test; each
        # entry of M still takes its terms in the loop's order (lengthwise, then sideways).
        for i in range(6, 9):
            a_l = hc_l * g_l[i]
            a_lat = hc_lat * g_lat[i]
            r_l = idx_l[i]
            r_lat = idx_lat[i]
            if a_l != 0.0 and a_lat != 0.0:
                for j in range(6):
                    M[r_l, j] += a_l * g_l[j]
                    M[r_lat, j] += a_lat * g_lat[j]
                for j in range(6, 9):
                    if r_l >= idx_l[j]:
                        M[r_l, idx_l[j]] += a_l * g_l[j]
                    if r_lat >= idx_lat[j]:
                        M[r_lat, idx_lat[j]] += a_lat * g_lat[j]
            elif a_l != 0.0:
                for j in range(6):
                    M[r_l, j] += a_l * g_l[j]
                for j in range(6, 9):
                    if r_l >= idx_l[j]:
                        M[r_l, idx_l[j]] += a_l * g_l[j]
            elif a_lat != 0.0:
                for j in range(6):
                    M[r_lat, j] += a_lat * g_lat[j]
                for j in range(6, 9):
                    if r_lat >= idx_lat[j]:
                        M[r_lat, idx_lat[j]] += a_lat * g_lat[j]
        D[D_SINK_SUM + s] += delta
        D[D_SINK_N + s] += 1.0
        D[dnormal] += pa * fnz + (f_long + f_comp) * tz + f_lat * lz
        D[dtraction + s] += f_long
        D[dpen] = max(D[dpen], delta)
        # the ground's wrench on the vehicle (settle criterion): force at the point p
        gx = pa * fnx + (f_long + f_comp) * tx + f_lat * lx
        gy = pa * fny + (f_long + f_comp) * ty + f_lat * ly
        gz = pa * fnz + (f_long + f_comp) * tz + f_lat * lz
        qx, qy, qz = px - rc[0], py - rc[1], pz - rc[2]
        D[dforce] += gx
        D[dforce + 1] += gy
        D[dforce + 2] += gz
        D[dmoment] += qy * gz - qz * gy
        D[dmoment + 1] += qz * gx - qx * gz
        D[dmoment + 2] += qx * gy - qy * gx
    for s_ in range(2):  # a link is taken up when the last wheel has passed it
        la = dl + LAID_SLOTS * s_
        if D[la + LAID_ON] > 0.0 and D[la + LAID_BEHIND] > 0.5 * p_link:
            D[la + LAID_ON] = 0.0


@njit(cache=True, _nrt=False)
def laid_link_lay(D, la, gx, gy, gz, hx, hy, fx, fy, fz, p_link, kind, params, grid,
                  grid_meta):
    """Lay a link on the edge a point of the belt meets (slots ``la`` of ``D``, see
    :data:`LAID_SLOTS`): centred where the point meets the rising face (g, world [m]), along
    the heading (hx, hy), its face at the height of the ground just beyond the face (a ray
    straight up from a quarter link ahead of g, from half a link below it).

    The detailed chain lays a link on the edge as the span ahead of the first wheel wraps
    it; the link stays there, fixed in the world (the lower run does not slip), while the
    wheels roll over it, and it spreads their load over its face and bridges the edge. The
    super-element's points move with the wheels and met the wall face 15-17 cm down, cutting
    the edge to 18-21 cm where the detailed chain's link sank 11 cm.
    """
    qx, qy, qz = gx + 0.25 * p_link * hx, gy + 0.25 * p_link * hy, gz - 0.5 * p_link
    up = ray_to_surface(qx, qy, qz, 0.0, 0.0, 1.0, kind, params, grid, grid_meta)
    if not up[0] > 0.0 or up[0] > 10.0 * p_link:
        return  # no ground above: not an edge to lay a link on
    D[la + LAID_ON] = 1.0
    D[la + LAID_X] = gx
    D[la + LAID_Y] = gy
    D[la + LAID_Z] = qz + up[0]
    D[la + LAID_HX] = hx
    D[la + LAID_HY] = hy
    D[la + LAID_DEPTH_LAST] = 0.0
    D[la + LAID_DEPTH] = 0.0
    # the belt behind it runs straight down to the run's first point (f: under the first
    # wheel), as it lies when the link is laid
    run = (gx - fx) * hx + (gy - fy) * hy - 0.5 * p_link
    D[la + LAID_SLOPE] = max(D[la + LAID_Z] - fz, 0.0) / run if run > 0.0 else 0.0


@njit(cache=True, inline="always")
def belt_tension(model, kin, loads, D, scratch):
    """Belt tension from the envelope of each side (:func:`belt_envelopes`), on sprocket,
    idler and support rollers (the hull) and the road wheels; the force on each roller into
    ``D``."""
    R, wheel_w, com_w = kin.R, kin.wheel_w, kin.com_w
    Fc, Tc, arm_F, arm_T = loads.Fc, loads.Tc, loads.arm_F, loads.arm_T
    hubs = model.hubs
    kinds, refs, rollers = model.belt_kind, model.belt_ref, model.roller_hubs
    droller = d_roller_load(model.arm_mass.shape[0])
    m = kinds.shape[1]
    fu, fv = scratch.fu, scratch.fv
    for s in range(2):
        tension = scratch.tension[s]
        D[D_TENSION + s] = tension
        for i in range(m):
            if fu[s, i] == 0.0 and fv[s, i] == 0.0:
                continue
            fw = _tmv(R, (-tension * fu[s, i], 0.0, tension * fv[s, i]))
            kind = kinds[s, i]
            if kind == 2:
                _push_arm(arm_F, arm_T, wheel_w, com_w, refs[s, i], fw[0], fw[1], fw[2])
                continue
            if kind == 3:
                o = _tmv(R, _tv(rollers[refs[s, i]], 0))
                D[droller + refs[s, i]] = tension * math.sqrt(fu[s, i] ** 2 + fv[s, i] ** 2)
            else:
                o = _tmv(R, _tv(hubs[s, kind], 0))
            tq = _tcross(o, fw)
            for j in range(3):
                Fc[j] += fw[j]
                Tc[j] += tq[j]


@njit(cache=True)
def _interp(x, xp, fp):
    """``np.interp`` at a scalar ``x`` for increasing ``xp``: numba's implementation of
    numpy's, operation for operation, without the three small arrays it builds per call."""
    n = xp.shape[0]
    if n == 1:
        return fp[0]
    if math.isnan(x):
        return x
    if x > xp[n - 1]:
        return fp[n - 1]
    if x < xp[0]:
        return fp[0]
    j = 0
    while j + 1 < n and x >= xp[j + 1]:  # xp[j] <= x < xp[j + 1]
        j += 1
    if j == n - 1 or xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    y = slope * (x - xp[j]) + fp[j]
    if math.isnan(y):  # from the other end, as numpy does
        y = slope * (x - xp[j + 1]) + fp[j + 1]
        if math.isnan(y) and fp[j] == fp[j + 1]:
            y = fp[j]
    return y


@njit(cache=True, inline="always")
def suspension(x, model, loads):
    """Torsion bars, stops and dampers: internal, on the arm coordinates only (``q_th``)."""
    damp_v, damp_f = model.damper_speed, model.damper_force
    preload, rate, damping = model.bar_preload, model.bar_rate, model.bar_damping
    jounce, k_jounce = model.jounce_angle, model.jounce_stiffness
    rebound, k_rebound = model.rebound_angle, model.rebound_stiffness
    c_stop, has_damper = model.stop_damping, model.has_damper
    arm_end, chassis_end, arm_pivot = model.damper_arm, model.damper_chassis, model.arm_pivot
    q_th = loads.q_th
    n = model.arm_mass.shape[0]
    xthd = x_thd(n)
    for a in range(n):
        th = x[X_TH + a]
        thd = x[xthd + a]
        q = -(preload[a] + rate[a] * th) - damping[a] * thd
        if th > jounce:
            q -= k_jounce * (th - jounce) + c_stop * thd
        elif th < rebound:
            q += k_rebound * (rebound - th) - c_stop * thd
        if has_damper[a]:
            lever = _troty(th, _tv(arm_end[a], 0))
            pivot = arm_pivot[a]
            end = chassis_end[a]
            ex_ = pivot[0] + lever[0] - end[0]
            ez_ = pivot[2] + lever[2] - end[2]
            ey_ = pivot[1] + lever[1] - end[1]
            inv = 1.0 / math.sqrt(ex_ * ex_ + ey_ * ey_ + ez_ * ez_)
            # d(length)/dθ = e · (y × lever) in the chassis frame.
            dl = (ex_ * lever[2] - ez_ * lever[0]) * inv
            force = _interp(dl * thd, damp_v, damp_f)
            q -= force * dl
        q_th[a] = q


@njit(cache=True, inline="always")
def drive_and_brake(x, h, inputs, model, loads):
    """Drive torque, internal track resistance and brake on the track drive coordinates (the
    brake's linear region implicit: stable at standstill)."""
    q_psi, M = loads.q_psi, loads.M
    rp, w_eps = model.pitch_radius, model.brake_speed
    f0, f1, weight = model.resistance_at_rest, model.resistance_per_speed, \
        model.resistance_weight
    n = model.arm_mass.shape[0]
    xpsid, upsi = x_psid(n), u_psi(n)
    for s in range(2):
        v_t = rp * x[xpsid + s]
        q_psi[s] += inputs[IN_TORQUE[s]]
        f_int = (f0 + f1 * abs(v_t)) * weight
        q_psi[s] -= rp * f_int * math.tanh(v_t / RESISTANCE_V_EPS)
        brake = max(inputs[IN_BRAKE[s]], 0.0)
        if brake > 0.0:
            w = x[xpsid + s]
            if abs(w) < w_eps:
                M[upsi + s, upsi + s] += h * brake / w_eps
                q_psi[s] -= brake * w / w_eps
            else:
                q_psi[s] -= brake * math.copysign(1.0, w)


@njit(cache=True, inline="always")
def mass_matrix(x, model, kin, loads):
    """The chassis's applied forces into ``f``; then the mass matrix (lower triangle: all the
    Cholesky solve reads) and the velocity-product terms of the arms and track drives, from
    their Jacobians written out by block: arm linear velocity [I | -[ρ]x R | ey x d], angular
    [0 | R | ey], ω in body axes."""
    R, M, f = kin.R, loads.M, loads.f
    arm_F, arm_T = loads.arm_F, loads.arm_T
    Fc = loads.Fc
    tb = _tmtv(R, _tv(loads.Tc, 0))
    for i in range(3):
        f[i] += Fc[i]
        f[3 + i] += tb[i]
    rct = (kin.rc[0], kin.rc[1], kin.rc[2])
    omt = (kin.Om[0], kin.Om[1], kin.Om[2])
    eyt = (kin.ey[0], kin.ey[1], kin.ey[2])
    com_w, pivot_w, q_th, q_psi = kin.com_w, kin.pivot_w, loads.q_th, loads.q_psi
    arm_mass, arm_inertia, drive_inertia = model.arm_mass, model.arm_inertia, \
        model.drive_inertia
    n = arm_mass.shape[0]
    xthd, xpsid, upsi = x_thd(n), x_psid(n), u_psi(n)
    for a in range(n):
        th = x[X_TH + a]
        thd = x[xthd + a]
        cw = _tv(com_w[a], 0)
        pw = _tv(pivot_w[a], 0)
        rho = _tsub(cw, rct)
        d = _tsub(cw, pw)
        ed = _tcross(eyt, d)
        m = arm_mass[a]
        # arm inertia about its mass centre in chassis axes: Ry(θ) diag(J) Ry(θ)ᵀ
        c = math.cos(th)
        sn = math.sin(th)
        j0 = arm_inertia[a, 0]
        j1 = arm_inertia[a, 1]
        j2 = arm_inertia[a, 2]
        i00 = c * c * j0 + sn * sn * j2
        i02 = c * sn * (j2 - j0)
        i22 = sn * sn * j0 + c * c * j2
        om_b = _tadd(omt, _tsc(thd, eyt))
        ddot = _tcross(om_b, d)
        rhodot = _tadd(_tcross(omt, _tsub(pw, rct)), ddot)
        c_lin = _tadd(_tcross(omt, rhodot),
                      _tsc(thd, _tadd(_tcross(_tcross(omt, eyt), d), _tcross(eyt, ddot))))
        c_ang = _tsc(thd, _tcross(omt, eyt))
        # world inertia products I v = R I_b Rᵀ v
        cb = _tmtv(R, c_ang)
        i_c = _tmv(R, (i00 * cb[0] + i02 * cb[2], j1 * cb[1], i02 * cb[0] + i22 * cb[2]))
        ob = _tmtv(R, om_b)
        i_om = _tmv(R, (i00 * ob[0] + i02 * ob[2], j1 * ob[1], i02 * ob[0] + i22 * ob[2]))
        gyro = _tcross(om_b, i_om)
        Fb = (arm_F[a, 0] - m * c_lin[0], arm_F[a, 1] - m * c_lin[1],
              arm_F[a, 2] - m * c_lin[2])
        Tb = (arm_T[a, 0] - i_c[0] - gyro[0], arm_T[a, 1] - i_c[1] - gyro[1],
              arm_T[a, 2] - i_c[2] - gyro[2])
        rb = _tmtv(R, rho)
        cbv = _tmtv(R, ed)
        col = 6 + a
        for i in range(3):
            M[i, i] += m
            bcol = _tcross((R[0, i], R[1, i], R[2, i]), rho)  # -ρ x R[:, i]
            for j in range(3):
                M[3 + i, j] += m * bcol[j]
            M[col, i] += m * ed[i]
        rr = rb[0] * rb[0] + rb[1] * rb[1] + rb[2] * rb[2]
        M[3, 3] += m * (rr - rb[0] * rb[0]) + i00
        M[4, 3] += -m * rb[1] * rb[0]
        M[4, 4] += m * (rr - rb[1] * rb[1]) + j1
        M[5, 3] += -m * rb[2] * rb[0] + i02
        M[5, 4] += -m * rb[2] * rb[1]
        M[5, 5] += m * (rr - rb[2] * rb[2]) + i22
        rc_ = _tcross(rb, cbv)
        M[col, 3] += m * rc_[0]
        M[col, 4] += m * rc_[1] + j1
        M[col, 5] += m * rc_[2]
        M[col, col] += m * (ed[0] * ed[0] + ed[1] * ed[1] + ed[2] * ed[2]) + j1
        fw = _tmtv(R, _tadd(_tcross(rho, Fb), Tb))
        for i in range(3):
            f[i] += Fb[i]
            f[3 + i] += fw[i]
        f[col] += _dot3(ed, Fb) + _dot3(eyt, Tb) + q_th[a]

    # track drives: axial inertia about the chassis y axis (body axis 1)
    for s in range(2):
        psid = x[xpsid + s]
        jd = drive_inertia[s]
        col = upsi + s
        om_b = _tadd(omt, _tsc(psid, eyt))
        c_ang = _tsc(psid, _tcross(omt, eyt))
        i_c = _tsc(jd * _dot3(eyt, c_ang), eyt)
        gyro = _tcross(om_b, _tsc(jd * _dot3(eyt, om_b), eyt))
        Tb = (-i_c[0] - gyro[0], -i_c[1] - gyro[1], -i_c[2] - gyro[2])
        M[4, 4] += jd
        M[col, 4] += jd
        M[col, col] += jd
        fw = _tmtv(R, Tb)
        for i in range(3):
            f[3 + i] += fw[i]
        f[col] += _dot3(eyt, Tb) + q_psi[s]


@njit(cache=True, inline="always")
def integrate(x, h, relax, kin, loads, scratch):
    """Solve M u̇ = f (with the settling damping ``relax`` [1/s], implicit) and take one
    semi-implicit Euler step of ``x``; records the chassis accelerations."""
    M, f = loads.M, loads.f
    n = kin.wheel_ch.shape[0]
    n_dof = n + 8
    xthd, xpsi, xpsid, xacc, xwdot = x_thd(n), x_psi(n), x_psid(n), x_acc(n), x_wdot(n)
    u = scratch.u
    wc = kin.wc
    # element loops, not slice copies (a slice copy may take a temporary: an allocation, which
    # the step compiled without reference counting cannot make)
    for k in range(3):
        u[k] = x[X_V + k]
        u[3 + k] = wc[k]
    for a in range(n):
        u[6 + a] = x[xthd + a]
    for k in range(2):
        u[6 + n + k] = x[xpsid + k]
    if relax > 0.0:
        for k in range(n_dof):
            dk = relax * M[k, k]
            f[k] -= dk * u[k]
            M[k, k] += h * dk

    udot = _solve_spd(M, f)
    for k in range(n_dof):  # loops, not array expressions: no temporaries
        u[k] += h * udot[k]
    for k in range(3):
        x[X_V + k] = u[k]
        x[X_W + k] = u[3 + k]
    for a in range(n):
        x[xthd + a] = u[6 + a]
    for k in range(2):
        x[xpsid + k] = u[6 + n + k]
    rc = kin.rc
    for k in range(3):
        x[X_R + k] = rc[k] + h * u[k]
    e0, e1, e2, e3 = x[X_Q], x[X_Q + 1], x[X_Q + 2], x[X_Q + 3]
    w0, w1, w2 = u[3], u[4], u[5]
    q0 = e0 + 0.5 * h * (-e1 * w0 - e2 * w1 - e3 * w2)
    q1 = e1 + 0.5 * h * (e0 * w0 + e2 * w2 - e3 * w1)
    q2 = e2 + 0.5 * h * (e0 * w1 + e3 * w0 - e1 * w2)
    q3 = e3 + 0.5 * h * (e0 * w2 + e1 * w1 - e2 * w0)
    nq = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    x[X_Q] = q0 / nq
    x[X_Q + 1] = q1 / nq
    x[X_Q + 2] = q2 / nq
    x[X_Q + 3] = q3 / nq
    for a in range(n):
        x[X_TH + a] += h * u[6 + a]
    for k in range(2):
        x[xpsi + k] += h * u[6 + n + k]
    for k in range(3):
        x[xacc + k] = udot[k]
        x[xwdot + k] = udot[3 + k]


@njit(cache=True)
def tree_step(x, h, inputs, model, ground, relax, D):
    """Advance the super-element vehicle by one step ``h`` [s] (state ``x`` in place).

    Parameters
    ----------
    x : float64[N_STATE]
        State vector (layout ``X_*``).
    h : float
        Step [s].
    inputs : float64[len(INPUT_NAMES)]
        Input ports in the order of ``ports.INPUTS`` (slots ``IN_*``): sprocket torques
        [N·m], brake torques [N·m], drawbar [N].
    model : TreeModel
        Vehicle parameters.
    ground : Ground
        Terrain and soils.
    relax : float
        Artificial mass-proportional damping rate for settling [1/s] (0 in a run).
    D : float64[N_D]
        Out: diagnostics of this step.
    """
    n = model.arm_mass.shape[0]
    step_into(x, h, inputs, model, ground, relax, D, new_kinematics(n), new_loads(n),
              new_scratch(n, model.belt_kind.shape[1]))


@njit(cache=True, inline="always")
def step_into(x, h, inputs, model, ground, relax, D, kin, loads, scratch):
    """:func:`tree_step` with its work arrays given (``kin``, ``loads``, ``scratch``: from
    :func:`new_kinematics`, :func:`new_loads`, :func:`new_scratch`; overwritten), so that a
    run of steps allocates them once."""
    n = model.arm_mass.shape[0]
    dpath = d_path(n, model.roller_hubs.shape[0])
    last = dpath + model.gp_side.shape[0]  # the last step's lengthwise ground force a side
    D[last] = D[d_traction(n)]
    D[last + 1] = D[d_traction(n) + 1]
    D[:dpath] = 0.0
    arm_kinematics(x, model, kin)
    chassis_loads(inputs, model, kin, loads)
    belt_envelopes(model, kin, scratch, D)
    ground_point_loads(x, h, model, ground, kin, loads, D, scratch)
    belt_tension(model, kin, loads, D, scratch)
    suspension(x, model, loads)
    drive_and_brake(x, h, inputs, model, loads)
    mass_matrix(x, model, kin, loads)
    integrate(x, h, relax, kin, loads, scratch)


# A call, not inlined into advance: compiled without reference counting (the step allocates
# nothing), the stages' reads of the NamedTuples' arrays take no reference counts (an atomic
# operation each, some hundred a step).
@njit(cache=True, error_model="numpy", _nrt=False)
def _step(x, h, inputs, model, ground, relax, D, kin, loads, scratch):
    """:func:`step_into`, compiled on its own without reference counting."""
    step_into(x, h, inputs, model, ground, relax, D, kin, loads, scratch)


# error_model="numpy": a division by zero gives inf or nan (caught as a non-finite state
# below) instead of numba's Python-style check and raise at every division, which made the
# step's code larger to compile and slower to run; the values are the same wherever no
# division by zero occurs.
@njit(cache=True, error_model="numpy", _nrt=False)
def advance(x, n_steps, h, inputs, packed_floats, packed_ints, field_fields, memory, relax, D):
    """Run ``n_steps`` steps of :func:`tree_step` in one compiled call; returns the number of
    steps done before the state became non-finite (``n_steps`` when all went well).

    ``packed_floats``, ``packed_ints`` are :func:`pack_kernel` of the vehicle's
    :class:`TreeModel` and :class:`Ground` (with its work arrays), ``field_fields`` is
    ``tuple(ground memory field)``. What crosses into compiled code is few arrays: numba
    types a NamedTuple argument in Python on every call (8 µs for :class:`TreeModel`, half a
    step's work) and unboxes every array of an argument (~0.1-0.25 µs each), and the ~40 work
    arrays allocated at every call cost ~5 µs; the NamedTuples are rebuilt here from views.
    """
    model, ground, kin, loads, scratch = unpack_kernel(packed_floats, packed_ints,
                                                       field_fields, memory)
    for i in range(n_steps):
        _step(x, h, inputs, model, ground, relax, D, kin, loads, scratch)
        for k in range(x.shape[0]):
            if not math.isfinite(x[k]):
                return i
    return n_steps


@njit(cache=True)
def output_values(x, D, pitch_radius, hull_offset, track_y, slip_floor, out, n_arms=N_ARMS):
    """Output ports into their slots of ``ports.OUTPUTS`` (hull mass centre; conventions of
    ``ports.py``); the :data:`MODEL_OUTPUTS` slots are left as they are.

    Parameters
    ----------
    x, D : float64 arrays
        State and diagnostics of the last step.
    pitch_radius : float
        Sprocket pitch radius [m].
    hull_offset : float64[3]
        Hull mass centre relative to the lumped mass centre, chassis frame [m].
    track_y : float64[2]
        Lateral track centres in the chassis frame [m].
    slip_floor : float
        Track speed below which slip is normalised by it [m/s].
    out : float64[number of output ports]
        Out: the values.
    n_arms : int
        Arms of the vehicle (two per station).
    """
    xpsid, xacc, xwdot = x_psid(n_arms), x_acc(n_arms), x_wdot(n_arms)
    R = rotation(x[X_Q:X_Q + 4])
    # 3-vectors as tuples (no allocation per call), the same float expressions as arrays
    om = _tmv(R, _tv(x, X_W))
    off = _tmv(R, hull_offset)
    vel = _tadd(_tv(x, X_V), _tcross(om, off))
    acc = _tadd(_tadd(_tv(x, xacc), _tcross(_tmv(R, _tv(x, xwdot)), off)),
                _tcross(om, _tcross(om, off)))
    out[OUT_SPEED] = vel[0] * R[0, 0] + vel[1] * R[1, 0] + vel[2] * R[2, 0]
    for i in range(3):
        out[OUT_POSITION[i]] = x[X_R + i] + off[i]
    # Z-Y-X angles: the same definition as the detailed model's outputs.tait_bryan
    out[OUT_ANGLES[0]] = math.atan2(R[2, 1], R[2, 2])
    out[OUT_ANGLES[1]] = math.asin(min(1.0, max(-1.0, -R[2, 0])))
    out[OUT_ANGLES[2]] = math.atan2(R[1, 0], R[0, 0])
    out[OUT_YAW_RATE] = om[2]
    out[OUT_VERTICAL_ACC] = acc[2]
    for s in range(2):
        out[OUT_SPROCKET_SPEED[s]] = x[xpsid + s]
        out[OUT_TENSION[s]] = D[D_TENSION + s]
        n_in = D[D_SINK_N + s]
        out[OUT_SINKAGE[s]] = D[D_SINK_SUM + s] / n_in if n_in > 0.0 else 0.0
        v_track = pitch_radius * x[xpsid + s]
        vs = _tadd(_tv(x, X_V), _tcross(om, _tmv(R, (0.0, track_y[s], 0.0))))
        v_ground = vs[0] * R[0, 0] + vs[1] * R[1, 0] + vs[2] * R[2, 0]
        out[OUT_SLIP[s]] = (v_track - v_ground) / max(abs(v_track), slip_floor)
    if n_arms == N_ARMS:  # the generic ports, found by name
        for a in range(N_ARMS):
            out[OUT_WHEEL_LOAD[a]] = D[D_WHEEL_LOAD + a]
    else:  # ports.output_ports(n): the wheel loads in a row, left front first
        for a in range(n_arms):
            out[OUT_WHEEL_LOAD0 + a] = D[D_WHEEL_LOAD + a]



@njit(cache=True)
def rut_outputs(x, field_fields, rear_x, track_y, width, gap, band, width_share, out,
                depth_slots, profile_starts, n_stations):
    """``rut_depth_*`` and ``rut_profile_*`` [m] of both tracks into ``out``, in one call.

    Each track's rear hub is taken to the world by the chassis pose in ``x`` and its rut
    profile is sampled behind it along the chassis heading (projected on the ground plane)
    with :func:`~..terrain.memory_kernel.rut_profile`. The float expressions are those of
    the former Python form, so the values are the same bit for bit; one compiled call saves
    the Python work of two sides (a third of the super-element's cost with the ground memory).

    Parameters
    ----------
    x : float64 array
        Super-element state (kernel layout ``X_*``).
    field_fields : tuple
        ``tuple(GroundMemory.field)``.
    rear_x, track_y : float64[2]
        Per side, the rear hub's longitudinal position and the track centre's lateral
        position in the chassis frame [m].
    width, gap, band, width_share : float
        Track width [m], the band's gap behind the hub and length [m], the share of the
        width sampled (``terrain/rut_outputs.py``).
    out : float64[number of output ports]
        Out: the rut slots are written.
    depth_slots, profile_starts : int64[2]
        Slots of ``rut_depth_<side>`` and of ``rut_profile_<side>_1``.
    n_stations : int
        Stations of each profile.
    """
    field = borrowed(GroundField(*field_fields))  # no reference counts per tile (..borrow)
    a = rotation_into(x[X_Q:X_Q + 4], np.empty((3, 3)))
    r00, r01, r02, r10, r11, r12 = a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2]
    norm = math.sqrt(r00 * r00 + r10 * r10)
    hx, hy = r00 / norm, r10 / norm
    for side in range(2):
        lx, ly = rear_x[side], track_y[side]
        px = x[X_R] + (r00 * lx + r01 * ly + r02 * 0.0)
        py = x[X_R + 1] + (r10 * lx + r11 * ly + r12 * 0.0)
        start = profile_starts[side]
        out[depth_slots[side]] = rut_profile(field, px, py, hx, hy, width, gap, band,
                                             width_share, out[start:start + n_stations])
