"""The assembled force model and the compiled sub-step loop.

:class:`ForceModel` is a frozen bundle of every element's parameters as contiguous arrays
(built once by :mod:`..model` from the vehicle data). :func:`advance` runs ``n_sub``
semi-implicit Euler steps of the whole vehicle in one nopython call: the Python level sees
one call per communication step. :func:`pack_system` gathers every array ``advance`` reads
into one compiled structure, so that call crosses into compiled code with one argument to
unbox instead of ~115 arrays (:func:`advance_packed`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, types
from numba.experimental import structref
from numba.extending import overload

from ...borrow import borrowed
from ...rigid import apply_force, body_point, rotation_matrices, semi_implicit_euler, world_omegas
from .contacts import sprocket_contacts, wheel_contacts
from .elements import bushings, rsda, tsda
from .ground import ground_forces, hold_ground_forces

# status codes returned by advance()
OK = 0
NAN_STATE = 1
DEEP_PENETRATION = 2
CHAIN_TORN = 3
STATUS_TEXT = {
    NAN_STATE: "non-finite state (NaN/inf): the integration diverged",
    DEEP_PENETRATION: "a wheel or sprocket penetrated a link beyond the bound (wheel through "
                      "the track)",
    CHAIN_TORN: "a pin stretched beyond the bound (link leaving the chain)",
}

# indices into the diagnostics vector filled by advance()
DIAG_PIN_STRETCH = 0      # largest pin point separation over the call [m]
DIAG_HUB_OFFSET = 1       # largest hub/pivot point separation over the call [m]
DIAG_PENETRATION = 2      # largest wheel/sprocket-on-link penetration over the call [m]
DIAG_WORK_IN = 3          # work of drive torques and drawbar over the call [J]
DIAG_BRAKE_WORK = 4       # work dissipated by the brakes over the call [J]
N_DIAG = 5

# indices into the input vector
IN_TORQUE_L, IN_TORQUE_R, IN_BRAKE_L, IN_BRAKE_R, IN_DRAWBAR = range(5)


class ForceModel(NamedTuple):
    """Every force element of the vehicle as arrays (SI units, body-frame geometry).

    Bushings (``bu_*``, element e joins bodies ``bu_body[e] = (a, b)``): two point pairs
    ``bu_pa[e, j]`` (body a frame), ``bu_pb[e, j]`` (body b frame); stiffness ``bu_k``
    [N/m], damping ``bu_c`` [N·s/m]; ``bu_free`` an a-frame direction left free (or 0);
    ``bu_kind`` 0 = track pin, 1 = hub/pivot.

    Rotational spring-dampers (``rs_*``): axis and reference vectors in the body frames,
    preload ``rs_t0`` [N·m], ``rs_k`` [N·m/rad], ``rs_c`` [N·m·s/rad], Coulomb friction
    ``rs_fric`` [N·m] regularised over ``rs_wreg`` [rad/s], table id ``rs_table`` (−1 none),
    bump stops at ``rs_lo``/``rs_hi`` [rad] with stiffness ``rs_klo``/``rs_khi`` [N·m/rad]
    and damping ``rs_cstop``.

    Translational spring-dampers (``ts_*``): points, preload ``ts_f0`` [N], ``ts_k``
    [N/m], free length ``ts_l0`` [m], ``ts_c`` [N·s/m], force-velocity table ``ts_table``.

    Tables: ``tab_x``, ``tab_y`` concatenated, table t spans ``tab_off[t]:tab_off[t+1]``.

    Wheels (``wh_*``, road wheels then idlers then sprockets): dual-disc contact and
    centre-guide parameters, see :func:`.contacts.wheel_contacts`.

    Sprocket teeth (``sp_*``), see :func:`.contacts.sprocket_contacts`.

    Links: rows ``side_lo[s]:side_hi[s]``; inner-face contact points ``link_cp``, guide
    horn point ``link_guide``, front-pin engagement points ``link_pin`` [K, 3] (link frame)
    meeting the sprocket gear rings at lateral offsets ``sp_rings``.

    Friction regularisation floor: ``*_fric_h_over_m`` = internal step / effective contact
    mass [s/kg] of wheel and sprocket contacts (see :func:`.contacts._penalty`; 0 = none).

    Drive: ``chassis`` row, ``hitch`` point (chassis frame), brake regularisation
    ``brake_k`` [N·m/rad], ``brake_c`` [N·m·s/rad], ``gravity`` [m/s²].

    Bounds for the divergence checks: ``max_penetration``, ``max_pin_stretch`` [m].
    """

    bu_body: np.ndarray
    bu_pa: np.ndarray
    bu_pb: np.ndarray
    bu_k: np.ndarray
    bu_c: np.ndarray
    bu_free: np.ndarray
    bu_kind: np.ndarray
    rs_body: np.ndarray
    rs_axis: np.ndarray
    rs_ua: np.ndarray
    rs_ub: np.ndarray
    rs_t0: np.ndarray
    rs_k: np.ndarray
    rs_c: np.ndarray
    rs_fric: np.ndarray
    rs_wreg: np.ndarray
    rs_table: np.ndarray
    rs_lo: np.ndarray
    rs_hi: np.ndarray
    rs_klo: np.ndarray
    rs_khi: np.ndarray
    rs_cstop: np.ndarray
    ts_body: np.ndarray
    ts_pa: np.ndarray
    ts_pb: np.ndarray
    ts_f0: np.ndarray
    ts_k: np.ndarray
    ts_l0: np.ndarray
    ts_c: np.ndarray
    ts_table: np.ndarray
    tab_x: np.ndarray
    tab_y: np.ndarray
    tab_off: np.ndarray
    wh_body: np.ndarray
    wh_side: np.ndarray
    wh_radius: np.ndarray
    wh_disc_offset: np.ndarray
    wh_disc_half_width: np.ndarray
    wh_guide_free: np.ndarray
    wh_guide_radius: np.ndarray
    wh_k: np.ndarray
    wh_c: np.ndarray
    wh_mu: np.ndarray
    wh_k_guide: np.ndarray
    wh_c_guide: np.ndarray
    wh_mu_guide: np.ndarray
    wh_reach: np.ndarray
    sp_body: np.ndarray
    sp_n_teeth: int
    sp_phase: np.ndarray
    sp_arc_centre_radius: float
    sp_arc_radius: float
    sp_tip_radius: float
    sp_pin_radius: float
    sp_rings: np.ndarray
    sp_half_width: float
    sp_k: float
    sp_c: float
    sp_mu: float
    sp_reach: float
    side_lo: np.ndarray
    side_hi: np.ndarray
    link_cp: np.ndarray
    link_guide: np.ndarray
    link_pin: np.ndarray
    v_eps: float
    wh_fric_h_over_m: float
    sp_fric_h_over_m: float
    chassis: int
    hitch: np.ndarray
    brake_k: float
    brake_c: float
    gravity: float
    max_penetration: float
    max_pin_stretch: float


class Work(NamedTuple):
    """Scratch and per-call accumulators (allocated once per vehicle, not state)."""

    rot: np.ndarray        # [n,3,3]
    ww: np.ndarray         # [n,3] world angular velocities
    force: np.ndarray      # [n,3]
    torque: np.ndarray     # [n,3] world axes
    bu_acc: np.ndarray     # [NB,3] mean force on body a over the call
    bu_stretch: np.ndarray  # [NB]
    rs_angle: np.ndarray   # [NR]
    rs_rate: np.ndarray    # [NR]
    ts_len: np.ndarray     # [NT]
    ts_rate: np.ndarray    # [NT]
    wh_acc: np.ndarray     # [NW,3] mean normal force of each wheel on the track
    sp_acc: np.ndarray     # [2] mean tooth torque
    spin_acc: np.ndarray   # [2] mean sprocket spin relative to the chassis
    pen: np.ndarray        # [1]
    diag: np.ndarray       # [N_DIAG]


def make_work(n_bodies: int, m: ForceModel) -> Work:
    """Allocate the scratch arrays for ``n_bodies`` bodies and model ``m``."""
    nb, nr, nt, nw = m.bu_body.shape[0], m.rs_body.shape[0], m.ts_body.shape[0], \
        m.wh_body.shape[0]
    return Work(
        rot=np.zeros((n_bodies, 3, 3)), ww=np.zeros((n_bodies, 3)),
        force=np.zeros((n_bodies, 3)), torque=np.zeros((n_bodies, 3)),
        bu_acc=np.zeros((nb, 3)), bu_stretch=np.zeros(nb),
        rs_angle=np.zeros(nr), rs_rate=np.zeros(nr),
        ts_len=np.zeros(nt), ts_rate=np.zeros(nt),
        wh_acc=np.zeros((nw, 3)), sp_acc=np.zeros(2), spin_acc=np.zeros(2), pen=np.zeros(1),
        diag=np.zeros(N_DIAG),
    )


@njit(cache=True, inline="always")
def element_forces(m, r, v, wk, rs_extra, ts_extra, with_energy):
    """Forces of all joints, springs and wheel/sprocket contacts (not ground, not drive).

    Expects ``wk.rot``/``wk.ww`` current. Adds into ``wk.force``/``wk.torque``; returns the
    elastic energy stored in these elements [J].
    """
    e = bushings(m.bu_body, m.bu_pa, m.bu_pb, m.bu_k, m.bu_c, m.bu_free, r, wk.rot, v,
                 wk.ww, wk.force, wk.torque, wk.bu_acc, wk.bu_stretch)
    e += rsda(m.rs_body, m.rs_axis, m.rs_ua, m.rs_ub, m.rs_t0, m.rs_k, m.rs_c, m.rs_fric,
              m.rs_wreg, m.rs_table, m.rs_lo, m.rs_hi, m.rs_klo, m.rs_khi, m.rs_cstop,
              m.tab_x, m.tab_y, m.tab_off, wk.rot, wk.ww, wk.torque, rs_extra,
              wk.rs_angle, wk.rs_rate, with_energy)
    e += tsda(m.ts_body, m.ts_pa, m.ts_pb, m.ts_f0, m.ts_k, m.ts_l0, m.ts_c, m.ts_table,
              m.tab_x, m.tab_y, m.tab_off, r, wk.rot, v, wk.ww, wk.force, wk.torque,
              ts_extra, wk.ts_len, wk.ts_rate)
    e += wheel_contacts(m.wh_body, m.wh_side, m.wh_radius, m.wh_disc_offset,
                        m.wh_disc_half_width, m.wh_guide_free, m.wh_guide_radius, m.wh_k,
                        m.wh_c, m.wh_mu, m.wh_k_guide, m.wh_c_guide, m.wh_mu_guide,
                        m.wh_reach,
                        m.side_lo, m.side_hi, m.link_cp, m.link_guide, m.v_eps,
                        m.wh_fric_h_over_m,
                        r, wk.rot, v, wk.ww, wk.force, wk.torque, wk.wh_acc, wk.pen)
    if m.sp_body.shape[0] > 0:
        e += sprocket_contacts(m.sp_body, m.sp_n_teeth, m.sp_phase, m.sp_arc_centre_radius,
                               m.sp_arc_radius, m.sp_tip_radius, m.sp_pin_radius,
                               m.sp_rings, m.sp_half_width, m.sp_k, m.sp_c, m.sp_mu, m.sp_reach,
                               m.side_lo, m.side_hi, m.link_pin, m.v_eps,
                               m.sp_fric_h_over_m, r, wk.rot, v,
                               wk.ww, wk.force, wk.torque, wk.sp_acc, wk.pen)
    return e


@njit(cache=True, inline="always")
def drive_forces(m, h, r, v, wk, inputs, brake_z):
    """Sprocket drive and brake torques (reaction on the chassis) and the drawbar pull.

    Brake: elasto-plastic stick element per sprocket, ``T = −clip(k_b·z + c_b·ω, ±T_b)``
    with the stick angle ``z`` (state) clipped at the slip limit; it holds a standstill
    exactly (no chatter, no creep) and slides with ``T_b`` otherwise.
    Returns ``(input power, brake power)`` [W].
    """
    c = m.chassis
    p_in = 0.0
    p_brake = 0.0
    for s in range(m.sp_body.shape[0]):
        b = m.sp_body[s]
        ex, ey, ez = wk.rot[b, 0, 1], wk.rot[b, 1, 1], wk.rot[b, 2, 1]
        wrel = ((wk.ww[b, 0] - wk.ww[c, 0]) * ex + (wk.ww[b, 1] - wk.ww[c, 1]) * ey
                + (wk.ww[b, 2] - wk.ww[c, 2]) * ez)
        wk.spin_acc[s] += wrel
        tdrive = inputs[IN_TORQUE_L + s]
        tb_max = inputs[IN_BRAKE_L + s]
        brake_z[s] += h * wrel
        tb = -(m.brake_k * brake_z[s] + m.brake_c * wrel)
        if tb > tb_max:
            tb = tb_max
        elif tb < -tb_max:
            tb = -tb_max
        zlim = tb_max / m.brake_k
        if brake_z[s] > zlim:
            brake_z[s] = zlim
        elif brake_z[s] < -zlim:
            brake_z[s] = -zlim
        t = tdrive + tb
        wk.torque[b, 0] += t * ex
        wk.torque[b, 1] += t * ey
        wk.torque[b, 2] += t * ez
        wk.torque[c, 0] -= t * ex
        wk.torque[c, 1] -= t * ey
        wk.torque[c, 2] -= t * ez
        p_in += tdrive * wrel
        p_brake += tb * wrel
    fd = inputs[IN_DRAWBAR]
    if fd != 0.0:
        hx, hy = wk.rot[c, 0, 0], wk.rot[c, 1, 0]
        hn = np.sqrt(hx * hx + hy * hy)
        fx, fy = -fd * hx / hn, -fd * hy / hn
        ax, ay, az, _px, _py, _pz, vx, vy, _vz = body_point(
            c, m.hitch[0], m.hitch[1], m.hitch[2], r, wk.rot, v, wk.ww)
        apply_force(c, ax, ay, az, fx, fy, 0.0, wk.force, wk.torque)
        p_in += fx * vx + fy * vy
    return p_in, p_brake


@njit(cache=True, inline="always")
def _finite(r, v, w, c):
    s = r[c, 0] + r[c, 1] + r[c, 2] + v[c, 0] + v[c, 1] + v[c, 2] + w[c, 0] + w[c, 1] + w[c, 2]
    return np.isfinite(s)


@njit(cache=True)
def advance(n_sub, h, r, q, v, w, mass, inertia, fixed, m, g, wk, inputs, rs_extra,
            ts_extra, brake_z, relax, soil_every):
    """Run ``n_sub`` semi-implicit Euler steps of size ``h`` [s] of the whole system.

    The soil wrench is evaluated every ``soil_every`` steps (with the shear increment of
    ``soil_every·h``) and held in between (multiple time stepping: the soil is the costliest
    element and far softer than pins and contacts; see :data:`..model.SOIL_SUBSTEPS`).

    Parameters
    ----------
    r, q, v, w, mass, inertia : arrays of :class:`..bodies.BodyArrays`, advanced in place.
    fixed : bool [n] bodies held still (test fixtures); all False for the vehicle.
    m : ForceModel
    g : ground.GroundModel (terrain + soil arguments and soil state, advanced in place).
    wk : Work (scratch; the per-call means and maxima are left in it).
    inputs : float [5] drive torques, brake torques, drawbar force (constant over the call).
    rs_extra, ts_extra : torques/forces from user elements per RSDA/TSDA element.
    brake_z : float [2] brake stick angles (state).
    relax : float artificial mass-proportional damping rate [1/s] for static settling (0 in
        dynamics): ``F −= relax·m·v``, ``τ −= relax·J·ω``.
    soil_every : int ≥ 1, soil sampling period in internal steps.

    Returns
    -------
    (status, k) : the status code (``OK`` or a divergence cause) and the sub-step reached.
    """
    # every array as a borrowed view (no reference counting inside the loop: ~10 % of it,
    # see ..borrow); the caller's arrays outlive this call, and no view leaves it
    r, q, v, w, mass, inertia, fixed, m, g, wk, inputs, rs_extra, ts_extra, brake_z = borrowed(
        (r, q, v, w, mass, inertia, fixed, m, g, wk, inputs, rs_extra, ts_extra, brake_z))
    nb = r.shape[0]
    wk.bu_acc[:] = 0.0
    wk.wh_acc[:] = 0.0
    wk.sp_acc[:] = 0.0
    wk.spin_acc[:] = 0.0
    wk.diag[:] = 0.0
    g.acc_force[:] = 0.0
    g.acc_pressure[:] = 0.0
    for k in range(n_sub):
        rotation_matrices(q, wk.rot)
        world_omegas(wk.rot, w, wk.ww)
        wk.force[:] = 0.0
        wk.torque[:] = 0.0
        for i in range(nb):
            wk.force[i, 2] -= mass[i] * m.gravity
        wk.pen[0] = 0.0
        element_forces(m, r, v, wk, rs_extra, ts_extra, False)
        p_in, p_brake = drive_forces(m, h, r, v, wk, inputs, brake_z)
        if k % soil_every == 0:
            ground_forces(g, soil_every * h, r, v, wk.rot, wk.ww, wk.force, wk.torque)
        else:
            hold_ground_forces(g, wk.force, wk.torque)
        if relax > 0.0:
            for i in range(nb):
                for a in range(3):
                    wk.force[i, a] -= relax * mass[i] * v[i, a]
                tx = relax * inertia[i, 0] * w[i, 0]
                ty = relax * inertia[i, 1] * w[i, 1]
                tz = relax * inertia[i, 2] * w[i, 2]
                for a in range(3):
                    wk.torque[i, a] -= wk.rot[i, a, 0] * tx + wk.rot[i, a, 1] * ty \
                        + wk.rot[i, a, 2] * tz
        semi_implicit_euler(h, r, q, v, w, mass, inertia, wk.rot, wk.force, wk.torque, fixed)
        wk.diag[DIAG_WORK_IN] += h * p_in
        wk.diag[DIAG_BRAKE_WORK] -= h * p_brake
        pin = 0.0
        hub = 0.0
        for e in range(m.bu_body.shape[0]):
            if m.bu_kind[e] == 0:
                pin = max(pin, wk.bu_stretch[e])
            else:
                hub = max(hub, wk.bu_stretch[e])
        wk.diag[DIAG_PIN_STRETCH] = max(wk.diag[DIAG_PIN_STRETCH], pin)
        wk.diag[DIAG_HUB_OFFSET] = max(wk.diag[DIAG_HUB_OFFSET], hub)
        wk.diag[DIAG_PENETRATION] = max(wk.diag[DIAG_PENETRATION], wk.pen[0])
        if not _finite(r, v, w, m.chassis):
            return NAN_STATE, k
        if wk.pen[0] > m.max_penetration:
            return DEEP_PENETRATION, k
        if pin > m.max_pin_stretch:
            return CHAIN_TORN, k
    for i in range(nb):
        if not (np.isfinite(r[i, 0] + r[i, 1] + r[i, 2]) and np.isfinite(v[i, 0] + v[i, 1]
                + v[i, 2] + w[i, 0] + w[i, 1] + w[i, 2])):
            return NAN_STATE, n_sub - 1
    inv = 1.0 / n_sub
    wk.bu_acc[:] *= inv
    wk.wh_acc[:] *= inv
    wk.sp_acc[:] *= inv
    wk.spin_acc[:] *= inv
    g.acc_force[:] *= inv
    g.acc_pressure[:] *= inv
    return OK, n_sub


@njit(cache=True)
def energy(r, q, v, w, mass, inertia, m, wk, rs_extra, ts_extra, out):
    """Energy terms of the current state [J]: ``out = (kinetic, gravity, elastic)``.

    Elastic energy covers pins, hubs, torsion bars, bump stops, springs, tensioner and
    wheel/sprocket contacts (the same kernels as the dynamics, evaluated once); soil and
    ground work is not conservative and is not included.
    """
    rotation_matrices(q, wk.rot)
    world_omegas(wk.rot, w, wk.ww)
    ke = 0.0
    pe = 0.0
    for i in range(r.shape[0]):
        ke += 0.5 * mass[i] * (v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2)
        ke += 0.5 * (inertia[i, 0] * w[i, 0] ** 2 + inertia[i, 1] * w[i, 1] ** 2
                     + inertia[i, 2] * w[i, 2] ** 2)
        pe += mass[i] * m.gravity * r[i, 2]
    wk.force[:] = 0.0
    wk.torque[:] = 0.0
    wk.pen[0] = 0.0
    el = element_forces(m, r, v, wk, rs_extra, ts_extra, True)
    out[0] = ke
    out[1] = pe
    out[2] = el


# The arguments of advance cross into compiled code one by one on every call: numba types and
# unboxes each array of the NamedTuples (ForceModel 70 fields, GroundModel, Work; ~115 arrays,
# measured ~60 us a call, as much as one internal step). A structref holds them all behind
# one pointer: built once per vehicle (pack_system), it costs ~1 us a call to pass. It holds
# the same arrays (no copy): the Python side keeps reading and writing them in place, and
# rebuilds the structure when it rebinds one of them (a replaced model or ground).
@structref.register
class SystemType(types.StructRef):
    """Numba type of :class:`PackedSystem` (fields: the arguments of :func:`advance`)."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class PackedSystem(structref.StructRefProxy):
    """Everything :func:`advance` reads and writes, behind one compiled reference (fields
    ``r, q, v, w, mass, inertia, fixed, m, g, wk, inputs, rs_extra, ts_extra, brake_z``,
    the same arrays as given to :func:`pack_system`)."""


PACKED_FIELDS = ("r", "q", "v", "w", "mass", "inertia", "fixed", "m", "g", "wk", "inputs",
                 "rs_extra", "ts_extra", "brake_z")
structref.define_boxing(SystemType, PackedSystem)


def _new_system(r, q, v, w, mass, inertia, fixed, m, g, wk, inputs, rs_extra, ts_extra,
                brake_z):
    raise NotImplementedError("compiled only: see pack_system")


@overload(_new_system)
def _new_system_impl(r, q, v, w, mass, inertia, fixed, m, g, wk, inputs, rs_extra, ts_extra,
                     brake_z):
    typ = SystemType(list(zip(PACKED_FIELDS, (r, q, v, w, mass, inertia, fixed, m, g, wk,
                                              inputs, rs_extra, ts_extra, brake_z),
                              strict=True)))

    def build(r, q, v, w, mass, inertia, fixed, m, g, wk, inputs, rs_extra, ts_extra, brake_z):
        st = structref.new(typ)
        st.r, st.q, st.v, st.w, st.mass, st.inertia, st.fixed = r, q, v, w, mass, inertia, fixed
        st.m, st.g, st.wk, st.inputs = m, g, wk, inputs
        st.rs_extra, st.ts_extra, st.brake_z = rs_extra, ts_extra, brake_z
        return st

    return build


@njit(cache=True)
def pack_system(r, q, v, w, mass, inertia, fixed, m, g, wk, inputs, rs_extra, ts_extra,
                brake_z):
    """The arguments of :func:`advance` after ``h`` as one :class:`PackedSystem` (the same
    arrays, not copies)."""
    return _new_system(r, q, v, w, mass, inertia, fixed, m, g, wk, inputs, rs_extra, ts_extra,
                       brake_z)


@njit(cache=True)
def advance_packed(s, n_sub, h, relax, soil_every):
    """:func:`advance` on a :func:`pack_system` structure: the same steps, the same results;
    returns ``(status, k)``."""
    return advance(n_sub, h, s.r, s.q, s.v, s.w, s.mass, s.inertia, s.fixed, s.m, s.g, s.wk,
                   s.inputs, s.rs_extra, s.ts_extra, s.brake_z, relax, soil_every)
