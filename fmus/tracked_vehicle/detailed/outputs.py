"""FMU outputs of the detailed vehicle from its state and the means of the last step.

Conventions (see :mod:`.ports`): speed along the chassis heading (horizontal projection of the
chassis x axis); roll/pitch/yaw Z-Y-X Tait-Bryan of the chassis; vertical acceleration of the
CHASSIS mass centre, as the mean over the communication step ((v_z,end − v_z,start)/dt, which
is the alias-free signal at the output rate); wheel loads, track tension, sprocket speeds and
slip as means over the step (tooth engagement and link passing ripple at hundreds of Hz, and
the lightly damped track wind-up on the soil, would otherwise alias into a sampled value):
slip = 1 − (mean ground speed of the track's side) / (mean sprocket spin · N·p/2π): the chain
moves N·p per sprocket revolution, so its speed uses the chain radius N·p/2π, not the pitch
radius R_p (which would bias every slip by +1.6 % on the M113; both fidelities agree).

Every output but the rut ones comes from one compiled pass (:func:`fill_outputs`) into the
output vector, in port order: the step's Python would otherwise cost more than the ~9
internal steps of a 1 ms macro step (issue 14, ``benchmarks/bench_ditch.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from ..bodies import BodyArrays, BodyIndex
from ..borrow import borrowed
from ..conventions import SLIP_SPEED_FLOOR
from ..ports import output_names, rut_profile_ports
from ..rigid import rotation_into
from ..terrain.memory_kernel import missing_tiles_near, rut_profile

_SIDE = ("left", "right")


@dataclass(frozen=True)
class OutputGeometry:
    """Fixed numbers the outputs need (from the vehicle data)."""

    pitch_radius: float        # sprocket pin circle [m]
    chain_radius: float        # N p / 2 pi: chain travel per radian of sprocket [m]
    track_y: np.ndarray        # [2] lateral track centre in the chassis frame [m]
    sprocket_x: float          # sprocket centre x, chassis frame [m]
    idler_x: float             # idler centre x, chassis frame [m]
    total_mass: float          # [kg]


#: the top span's links hang inner face down: chassis-z component of their z axis below this
TOP_SPAN_FACING = -0.9
#: the outputs :func:`fill_outputs` writes, in this order into its ``slots``
KERNEL_OUTPUTS = ("speed", "x", "y", "z", "roll", "pitch", "yaw", "yaw_rate",
                  "vertical_acceleration", "vehicle_mass",
                  "sprocket_speed_left", "sprocket_speed_right", "slip_left", "slip_right",
                  "track_tension_left", "track_tension_right", "sinkage_left",
                  "sinkage_right")
_SIDE_OUTPUTS = 10  # first per-side entry of KERNEL_OUTPUTS


@dataclass(frozen=True)
class OutputLayout:
    """Index arrays of the vehicle for :func:`fill_outputs` (made once per vehicle)."""

    slots: np.ndarray        # int [len(KERNEL_OUTPUTS)] slot of each kernel output
    wheel_slots: np.ndarray  # int [2, n] slots of road_wheel_load_<side>_<k>
    links: np.ndarray        # int [2, 2] body rows start, stop of each side's links
    pins: np.ndarray         # int [P] bushing rows of the pins, left then right
    pin_off: np.ndarray      # int [3] each side's pins span pin_off[s]:pin_off[s+1]
    wheels: np.ndarray       # int [2, n] wheel-contact rows of the road wheels
    sprockets: np.ndarray    # int [2] body rows
    geometry: np.ndarray     # [6] chain radius, track_y left/right, sprocket x, idler x, mass


def output_layout(names: tuple[str, ...], index: BodyIndex, geo: OutputGeometry,
                  pin_rows: tuple[np.ndarray, np.ndarray],
                  road_wheel_rows: np.ndarray) -> OutputLayout:
    """The :class:`OutputLayout` of output vector ``names`` for this vehicle."""
    at = {n: i for i, n in enumerate(names)}
    n_wheels = index.n_wheels
    side = ("left", "right")
    return OutputLayout(
        slots=np.array([at[n] for n in KERNEL_OUTPUTS], dtype=np.int64),
        wheel_slots=np.array([[at[f"road_wheel_load_{side[s]}_{k + 1}"]
                               for k in range(n_wheels)] for s in range(2)], dtype=np.int64),
        links=np.array([[sl.start, sl.stop] for sl in index.links], dtype=np.int64),
        pins=np.concatenate(pin_rows).astype(np.int64),
        pin_off=np.array([0, len(pin_rows[0]), len(pin_rows[0]) + len(pin_rows[1])],
                         dtype=np.int64),
        wheels=np.ascontiguousarray(road_wheel_rows, dtype=np.int64),
        sprockets=np.asarray(index.sprockets, dtype=np.int64),
        geometry=np.array([geo.chain_radius, geo.track_y[0], geo.track_y[1], geo.sprocket_x,
                           geo.idler_x, geo.total_mass]))


@njit(cache=True)
def _rotation(q, i):
    """A(q[i]) (:func:`..rigid.rotation_into`, the expressions of the outputs' conventions)."""
    return rotation_into(q[i], np.empty((3, 3)))


@njit(cache=True)
def chassis_yaw(q, c):
    """Yaw [rad] of body ``c`` (Z-Y-X Tait-Bryan, as :func:`..conventions.tait_bryan`)."""
    e0, e1, e2, e3 = q[c, 0], q[c, 1], q[c, 2], q[c, 3]
    return math.atan2(2.0 * (e1 * e2 + e0 * e3), 1.0 - 2.0 * (e2 * e2 + e3 * e3))


@njit(cache=True)
def _track_tension(r, rot, c, lo, hi, pins, p0, p1, link0, pin_force, x_lo, x_hi):
    """Mean pin force along link a's chain direction over the free top-span pins: both
    links upside down in the chassis frame and between the idler and sprocket centres
    (``rot[c]`` the chassis frame; every pin of the side when none is free)."""
    n = hi - lo
    total = 0.0
    count = 0
    for pass_ in range(2):  # pass 0: free top-span pins; pass 1 (none found): all pins
        for i in range(n):
            if pass_ == 0:
                free = True
                for j in (i, (i + 1) % n):
                    b = lo + j
                    zdown = (rot[b, 0, 2] * rot[c, 0, 2] + rot[b, 1, 2] * rot[c, 1, 2]
                             + rot[b, 2, 2] * rot[c, 2, 2])
                    x = ((r[b, 0] - r[c, 0]) * rot[c, 0, 0] + (r[b, 1] - r[c, 1]) * rot[c, 1, 0]
                         + (r[b, 2] - r[c, 2]) * rot[c, 2, 0])
                    free = free and zdown < TOP_SPAN_FACING and x_lo < x < x_hi
                if not free:
                    continue
            e = pins[p0 + i]
            a = link0 + (e - pins[p0])
            total += (pin_force[e, 0] * rot[a, 0, 1] + pin_force[e, 1] * rot[a, 1, 1]
                      + pin_force[e, 2] * rot[a, 2, 1])
            count += 1
        if count > 0:
            break
    return total / count if count > 0 else math.nan


@njit(cache=True)
def fill_outputs(r, q, v, w, c, rot, slots, wheel_slots, links, pins, pin_off, wheels,
                 sprockets, geometry, pin_force, wheel_force, link_sinkage, link_pressure,
                 vz_start, dt, r0, yaw0, spins, means, floor, out):
    """Every output but the rut ones into ``out`` at the layout's slots (one pass).

    ``rot`` [n, 3, 3] are the rotation matrices the tension uses (the integrator's scratch,
    one internal step old, after a step); ``means`` says whether (``r0``, ``yaw0``,
    ``spins``) give the step means of the chassis position, yaw and relative sprocket spins
    (else the instantaneous values, at creation); ``floor`` the slip's speed floor [m/s].
    """
    ac = _rotation(q, c)
    yaw = math.atan2(ac[1, 0], ac[0, 0])
    pitch = math.asin(min(max(-ac[2, 0], -1.0), 1.0))
    roll = math.atan2(ac[2, 1], ac[2, 2])
    hn = math.sqrt(ac[0, 0] * ac[0, 0] + ac[1, 0] * ac[1, 0])
    hx, hy = ac[0, 0] / hn, ac[1, 0] / hn
    ww = ac @ w[c]
    out[slots[0]] = v[c, 0] * hx + v[c, 1] * hy
    out[slots[1]] = r[c, 0]
    out[slots[2]] = r[c, 1]
    out[slots[3]] = r[c, 2]
    out[slots[4]] = roll
    out[slots[5]] = pitch
    out[slots[6]] = yaw
    out[slots[7]] = ww[2]
    out[slots[8]] = (v[c, 2] - vz_start) / dt if dt > 0 else 0.0
    out[slots[9]] = geometry[5]
    if means:
        vmx, vmy = (r[c, 0] - r0[0]) / dt, (r[c, 1] - r0[1]) / dt
        d = yaw - yaw0
        yaw_rate_mean = math.atan2(math.sin(d), math.cos(d)) / dt
    x_lo, x_hi = min(geometry[3], geometry[4]), max(geometry[3], geometry[4])
    n_left = links[0, 1] - links[0, 0]
    for s in range(2):
        ty = geometry[1 + s]
        if means:
            spin = spins[s]
            v_side = vmx * hx + vmy * hy - yaw_rate_mean * ty
        else:
            sp = sprockets[s]
            asp = _rotation(q, sp)
            wsp = asp @ w[sp]
            spin = ((wsp[0] - ww[0]) * asp[0, 1] + (wsp[1] - ww[1]) * asp[1, 1]
                    + (wsp[2] - ww[2]) * asp[2, 1])
            ax, ay, az = ac[0, 1] * ty, ac[1, 1] * ty, ac[2, 1] * ty  # the track's arm
            vx = v[c, 0] + ww[1] * az - ww[2] * ay
            vy = v[c, 1] + ww[2] * ax - ww[0] * az
            v_side = vx * hx + vy * hy
        v_track = spin * geometry[0]
        out[slots[_SIDE_OUTPUTS + s]] = spin
        out[slots[_SIDE_OUTPUTS + 2 + s]] = (v_track - v_side) / max(abs(v_track), floor)
        out[slots[_SIDE_OUTPUTS + 4 + s]] = _track_tension(
            r, rot, c, links[s, 0], links[s, 1], pins, pin_off[s], pin_off[s + 1],
            links[s, 0], pin_force, x_lo, x_hi)
        # sinkage: mean over the links in soil contact of their touching sub-areas' mean
        row0 = 0 if s == 0 else n_left
        row1 = n_left if s == 0 else link_sinkage.shape[0]
        total = 0.0
        n_in = 0
        for i in range(row0, row1):
            z = 0.0
            k = 0
            for j in range(link_sinkage.shape[1]):
                if link_pressure[i, j] > 0.0:
                    z += link_sinkage[i, j]
                    k += 1
            if k > 0:
                total += z / k
                n_in += 1
        out[slots[_SIDE_OUTPUTS + 6 + s]] = total / n_in if n_in > 0 else 0.0
        for k in range(wheels.shape[1]):
            f = wheel_force[wheels[s, k]]
            out[wheel_slots[s, k]] = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])


def compute_outputs(b: BodyArrays, index: BodyIndex, geo: OutputGeometry, *,
                    pin_rows: tuple[np.ndarray, np.ndarray], pin_force: np.ndarray,
                    wheel_force: np.ndarray, road_wheel_rows: np.ndarray,
                    link_sinkage: np.ndarray, link_pressure: np.ndarray,
                    vz_start: float, dt: float,
                    rot: np.ndarray | None = None,
                    step_means: tuple[np.ndarray, float, np.ndarray] | None = None,
                    rut: dict[str, float] | None = None) -> dict[str, float]:
    """All output port values (:func:`.ports.output_names` of the vehicle's station count).

    Parameters
    ----------
    pin_force : [NB, 3] mean force of each bushing on its body a (pins first) [N].
    wheel_force : [NW, 3] mean normal force of each wheel on the track [N].
    link_sinkage, link_pressure : [L, S] soil sinkage [m] and mean pressure [Pa] per
        sub-area of every link (left links first).
    vz_start : chassis vertical velocity at the start of the step [m/s].
    rot : [n, 3, 3] rotation matrices of the bodies, optional (the integrator's scratch, one
        internal step old: used only for the time-averaged track tension); default from q.
    step_means : (chassis position at the step start [3], yaw at the start, mean relative
        sprocket spins [2]), optional: sprocket speeds and slip as step means; default the
        instantaneous values (at creation).
    rut : ``rut_depth_*`` and ``rut_profile_*`` [m] from the ground memory (default 0).
    """
    names = output_names(index.n_wheels)
    layout = output_layout(names, index, geo, pin_rows, road_wheel_rows)
    values = np.zeros(len(names))
    output_vector(b, index.chassis, layout, pin_force, wheel_force, link_sinkage,
                  link_pressure, vz_start, dt, rot, step_means, values)
    out = dict(zip(names, values.tolist(), strict=True))
    out.update(dict.fromkeys((p.name for p in rut_profile_ports()), 0.0))
    out.update({"rut_depth_left": 0.0, "rut_depth_right": 0.0, **(rut or {})})
    return out


def output_vector(b: BodyArrays, chassis: int, layout: OutputLayout, pin_force: np.ndarray,
                  wheel_force: np.ndarray, link_sinkage: np.ndarray,
                  link_pressure: np.ndarray, vz_start: float, dt: float,
                  rot: np.ndarray | None,
                  step_means: tuple[np.ndarray, float, np.ndarray] | None,
                  out: np.ndarray) -> None:
    """:func:`compute_outputs` into the vector ``out`` (port order; rut slots untouched)."""
    if rot is None:
        from ..conventions import rotation_matrix

        rot = rotation_matrix(b.q)
    if step_means is None:
        r0, yaw0, spins, means = b.r[chassis], 0.0, np.zeros(2), False
    else:
        (r0, yaw0, spins), means = step_means, True
    fill_outputs(b.r, b.q, b.v, b.w, chassis, rot, layout.slots, layout.wheel_slots,
                 layout.links, layout.pins, layout.pin_off, layout.wheels, layout.sprockets,
                 layout.geometry, pin_force, wheel_force, link_sinkage, link_pressure,
                 float(vz_start), float(dt), r0, float(yaw0), spins, means,
                 SLIP_SPEED_FLOOR, out)


# --- the step's outputs in one compiled call -------------------------------------------------


class StepOutputs(NamedTuple):
    """What :func:`step_outputs` reads besides the packed system (made once per vehicle and
    held by :func:`..holder.hold`): the :class:`OutputLayout`'s arrays, the chassis row,
    the slip's speed floor [m/s], ``r0`` [3] the chassis position at the step's start (filled
    by the step), and the rut outputs: ``rut_on`` (a ground memory), ``rut_slots`` [5]
    (depth left, right, first profile slot left, right, stations) and ``rut_geo`` [7] (rear
    hub x in the chassis frame, track y left, right, track width, gap, band [m], width
    share [-])."""

    slots: np.ndarray
    wheel_slots: np.ndarray
    links: np.ndarray
    pins: np.ndarray
    pin_off: np.ndarray
    wheels: np.ndarray
    sprockets: np.ndarray
    geometry: np.ndarray
    chassis: int
    floor: float
    r0: np.ndarray
    rut_on: bool
    rut_slots: np.ndarray
    rut_geo: np.ndarray


def step_outputs_pack(layout: OutputLayout, chassis: int, rut_on: bool,
                      rut_slots: tuple[int, int, int, int, int],
                      rut_geo: tuple[float, ...]) -> StepOutputs:
    """The :class:`StepOutputs` of a vehicle (see there for the arguments)."""
    return StepOutputs(layout.slots, layout.wheel_slots, layout.links, layout.pins,
                       layout.pin_off, layout.wheels, layout.sprockets, layout.geometry,
                       int(chassis), float(SLIP_SPEED_FLOOR), np.zeros(3), bool(rut_on),
                       np.array(rut_slots, dtype=np.int64),
                       np.array(rut_geo, dtype=np.float64))


@njit(cache=True)
def rut_into(q, r, c, field, rut_slots, rut_geo, out):
    """The rut outputs into their slots of ``out``: the expressions of the vehicle's Python
    ``_rut_into`` (heading norm written out, rear hubs by ``@``: both equal numpy's bit for
    bit) and :func:`..terrain.memory_kernel.rut_profile` per track."""
    ac = rotation_into(q[c], np.empty((3, 3)))
    norm = math.sqrt(ac[0, 0] * ac[0, 0] + ac[1, 0] * ac[1, 0])
    hx, hy = ac[0, 0] / norm, ac[1, 0] / norm
    k = rut_slots[4]
    for side in range(2):
        rear = r[c] + ac @ np.array([rut_geo[0], rut_geo[1 + side], 0.0])
        lo = rut_slots[2 + side]
        out[rut_slots[side]] = rut_profile(field, rear[0], rear[1], hx, hy, rut_geo[3],
                                           rut_geo[4], rut_geo[5], rut_geo[6],
                                           out[lo:lo + k])


@njit(cache=True)
def step_outputs(s, held, vz_start, dt, yaw0, out):
    """Every output of a step (:func:`fill_outputs` with the step means, then the rut
    outputs) into ``out`` from the packed system ``s`` (:func:`.dynamics.system.
    pack_system`) and the held :class:`StepOutputs`; True if all are finite."""
    p = borrowed(held.value)  # no reference counts in the loops (..borrow)
    wk = s.wk
    fill_outputs(s.r, s.q, s.v, s.w, p.chassis, wk.rot, p.slots, p.wheel_slots, p.links,
                 p.pins, p.pin_off, p.wheels, p.sprockets, p.geometry, wk.bu_acc,
                 wk.wh_acc, s.g.sinkage, s.g.acc_pressure, vz_start, dt, p.r0, yaw0,
                 wk.spin_acc, True, p.floor, out)
    if p.rut_on:
        rut_into(s.q, s.r, p.chassis, borrowed(s.g.field), p.rut_slots, p.rut_geo, out)
    for i in range(out.shape[0]):
        if not math.isfinite(out[i]):
            return False
    return True


@njit(cache=True)
def missing_tiles_packed(s, held, grow):
    """Tiles not made yet in the ground memory within ``grow`` [m] of each track's box of
    links (:func:`..terrain.memory_kernel.missing_tiles_near` per track, summed)."""
    links = held.value.links
    field, r = borrowed((s.g.field, s.r))  # no reference counts per tile (..borrow)
    need = 0
    for side in range(links.shape[0]):
        need += missing_tiles_near(field, r, links[side, 0], links[side, 1], grow)
    return need
