"""Per-link soil force element (paper section 2.1), compiled, over n sub-areas per link.

Each link carries S sub-areas on its ground face (paper: n = 4). For each sub-area centre the
sinkage Δ along the link normal u'3 comes from the terrain's ray query (the iteration of paper
Eq. 6–8 lives in the terrain kernel), Δ̇ = −v·u'3 (Eq. 10), and the soil law of the soil
patch under the point gives the normal pressure and the lengthwise/sideways shear stresses
(:func:`.laws.point_stresses`). The force acts at the sub-area centre, so uneven sinkage along
or across the link also gives a moment about the link origin.

State per sub-area (``state[L, S, N_SOIL_STATE]``): the shear displacements j_long = ∫ v·u'2 dt
and j_lat = ∫ v·u'1 dt, integrated only while the sub-area carries pressure and restarted from
zero at each new contact (Eq. 13); the contact flag; and the largest sinkage z_max of the
current stay below the surface (repetitive law; reset once the point is above the surface, so
a link lifted elastically between two road wheels reloads along its unloading line).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numba import njit

from ..terrain.kernel import (
    TOLERANCE,
    height_gradient,
    level_over,
    ray_on_level,
    ray_to_surface,
    soil_index_point,
)
from ..terrain.memory_kernel import M_INV_CELL, NO_TILE, _cell_of, read_near_all, write_footprint
from ._numba_cache import install as _install_stamped_cache
from .laws import point_stresses
from .memory_law import memory_point_stresses, plastic_depth, shear_from_soil, shear_to_soil
from .parameters import F_K_C, F_K_PHI, F_LAW, LAW_FIRM

# Recompile when the terrain kernel or the laws change, not only this file (see _numba_cache).
_install_stamped_cache(Path(__file__).parent)

S_J_LONG = 0  # shear displacement along u'2 [m]
S_J_LAT = 1  # shear displacement along u'1 [m]
S_IN_CONTACT = 2  # 1.0 while the sub-area carries pressure, LIFTED, else 0.0
S_Z_MAX = 3  # largest sinkage of the current stay below the surface [m]
S_RECORDED = 4  # ground memory: largest depth last written to the soil (surface normal) [m]
N_SOIL_STATE = 5
# S_IN_CONTACT of a sub-area that parted from soil it gripped in this passage (memory law):
# its shear displacement keeps integrating the slip until it grips again or turns away.
LIFTED = 0.25

# A link face whose normal is within ~78° of the surface normal (cos = 0.2) can touch the
# soil; the top run and links turning round the sprocket/idler cannot, and a near-horizontal
# ray would make the terrain's ray iteration ill-conditioned.
FACING_MIN = 0.2


@njit(cache=True, inline="always")
def _above_ground(px, py, pz, kind, params, grid, grid_meta):
    """Whether the point is at or above the ground right below it (within the ray's
    tolerance). Then the ray along the link normal finds no sinkage: its first evaluation is
    this same gap, and a gap <= ``TOLERANCE`` gives a crossing at s <= 0 or none
    (:func:`..terrain.kernel.ray_crossing`). One surface evaluation instead of the ray's
    march: out-of-contact sub-areas of facing links (the track's rising runs, links lifted
    between wheels, the lower run above a ditch floor) cost ~2.6 evaluations a ray
    (``benchmarks/bench_ditch.py --kernels``)."""
    z, _zx, _zy = height_gradient(px, py, kind, params, grid, grid_meta)
    return z - pz <= TOLERANCE


#: Relative and absolute slack [-], [m] of :func:`_above_rut`'s bounds: far above the rounding
#: of the ray's arithmetic (~1e-16 relative) and its tolerance (``TOLERANCE`` / u'3z <= 5e-10 m).
RUT_SLACK = 1.0e-9


@njit(cache=True, inline="always")
def _above_rut(px, py, gap, ux, uy, uz, kind, params, keys, slots, cells, inv_cell, tile):
    """Whether a sub-area ``gap`` [m] (> 0) below the original surface right beneath it lies
    surely above the deformed surface, so that the ray along u'3 (``ux, uy, uz``, uz > 0) and
    the field read at its crossing would find it there (``delta <= rut``: no contact).

    Claimed only where the exact bound holds: the original surface is one level plane
    (:func:`..terrain.kernel.level_over`) over every X the ray can reach, its crossing lies in
    the same field cell as the point, and the gap (with slack for the ray's tolerance and
    rounding) is below that cell's rut. On a level plane the ray's sinkage is at most
    (gap + tolerance)·|u|/uz and the surface normal is vertical, so the kernel's test
    ``delta <= rut_v / (u'3 · n)`` follows from ``gap < rut_v`` with that slack. One surface
    evaluation and one field read instead of the ray's march (~70 ns): out-of-contact
    sub-areas in the rut, between the road wheels, are most of those below the original
    surface on soft soil (``benchmarks/bench_ditch.py --kernels``).
    """
    reach = (gap + RUT_SLACK) * (1.0 + RUT_SLACK) * math.sqrt(ux * ux + uy * uy + uz * uz) / uz
    hx = reach * abs(ux) * (1.0 + RUT_SLACK) + RUT_SLACK
    hy = reach * abs(uy) * (1.0 + RUT_SLACK) + RUT_SLACK
    if not level_over(px, hx, kind, params):
        return False
    i0, j0 = _cell_of(inv_cell, px - hx, py - hy)
    i1, j1 = _cell_of(inv_cell, px + hx, py + hy)
    if i0 != i1 or j0 != j1:
        return False
    rut_v, _depth, _jx, _jy = read_near_all(keys, slots, cells, inv_cell, px, py, tile)
    return (gap + RUT_SLACK) * (1.0 + RUT_SLACK) < rut_v * (1.0 - RUT_SLACK)


@njit(cache=True)
def _leave_contact(state, pressure, sinkage, i, s):
    state[i, s, S_J_LONG] = 0.0
    state[i, s, S_J_LAT] = 0.0
    state[i, s, S_IN_CONTACT] = 0.0
    state[i, s, S_Z_MAX] = 0.0
    state[i, s, S_RECORDED] = 0.0
    pressure[i, s] = 0.0
    sinkage[i, s] = 0.0


@njit(cache=True, inline="always")
def _lift(state, pressure, sinkage, i, s, dj_long, dj_lat):
    """Out of contact between two grips of the same passage: j keeps the slip (j = i·x)."""
    state[i, s, S_J_LONG] += dj_long
    state[i, s, S_J_LAT] += dj_lat
    state[i, s, S_IN_CONTACT] = LIFTED
    state[i, s, S_Z_MAX] = 0.0
    state[i, s, S_RECORDED] = 0.0
    pressure[i, s] = 0.0
    sinkage[i, s] = 0.0


@njit(cache=True)
def link_soil_wrench(pos, rot, vel, omega, sub_offsets, sub_area, width_b,
                     soil_table, patches, kind, params, grid, grid_meta, dt,
                     state, force, moment, pressure, sinkage):
    """Soil forces on L links, in place.

    Parameters
    ----------
    pos : float64[L, 3]
        Link origins, world [m].
    rot : float64[L, 3, 3]
        Columns u'1 (lateral x'), u'2 (longitudinal y'), u'3 (normal z', out of the ground
        face) in world coordinates (the paper's A).
    vel : float64[L, 3]
        World velocity of each link origin [m/s].
    omega : float64[L, 3]
        World angular velocity [rad/s].
    sub_offsets : float64[S, 3]
        Sub-area centres in the link frame, on the ground face [m].
    sub_area : float
        Area of each sub-area [m²].
    width_b : float
        Bekker width b [m]: the track width, the smaller side of the track's loaded area
        (paper Eq. 11; a single link's 0.15 m length is not the b of the track's patch).
    soil_table : float64[nsoil, N_SOIL_FIELDS]
        Soil kernel rows (``soil_table``).
    patches, kind, params, grid, grid_meta
        Terrain description, passed through to the terrain kernel.
    dt : float
        Time over which the shear displacement is integrated [s] (the sub-step).
    state : float64[L, S, N_SOIL_STATE]
        Per sub-area soil state, updated.
    force, moment : float64[L, 3]
        Out: soil force on each link and its moment about the link origin, world [N], [N·m].
    pressure, sinkage : float64[L, S]
        Out: normal pressure [Pa] and sinkage along u'3 [m]. The sinkage is 0 above the
        surface and for faces turned away from the ground; while parted on rebound it is the
        geometric sinkage with zero pressure, so "in soil contact" means pressure > 0.
    """
    n_links = pos.shape[0]
    n_sub = sub_offsets.shape[0]
    for i in range(n_links):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        mx = 0.0
        my = 0.0
        mz = 0.0
        u1x, u1y, u1z = rot[i, 0, 0], rot[i, 1, 0], rot[i, 2, 0]
        u2x, u2y, u2z = rot[i, 0, 1], rot[i, 1, 1], rot[i, 2, 1]
        u3x, u3y, u3z = rot[i, 0, 2], rot[i, 1, 2], rot[i, 2, 2]
        wx, wy, wz = omega[i, 0], omega[i, 1], omega[i, 2]
        if not (math.isfinite(pos[i, 0] + pos[i, 1] + pos[i, 2] + u3x + u3y + u3z)
                and math.isfinite(vel[i, 0] + vel[i, 1] + vel[i, 2] + wx + wy + wz)):
            raise ValueError("link_soil_wrench: NaN or inf in a link's pose or velocity")
        if not u3z > FACING_MIN:
            for s in range(n_sub):
                _leave_contact(state, pressure, sinkage, i, s)
            force[i, 0] = 0.0
            force[i, 1] = 0.0
            force[i, 2] = 0.0
            moment[i, 0] = 0.0
            moment[i, 1] = 0.0
            moment[i, 2] = 0.0
            continue
        for s in range(n_sub):
            ox, oy, oz = sub_offsets[s, 0], sub_offsets[s, 1], sub_offsets[s, 2]
            # lever arm R·offset, world
            rx = u1x * ox + u2x * oy + u3x * oz
            ry = u1y * ox + u2y * oy + u3y * oz
            rz = u1z * ox + u2z * oy + u3z * oz
            px = pos[i, 0] + rx
            py = pos[i, 1] + ry
            pz = pos[i, 2] + rz
            if _above_ground(px, py, pz, kind, params, grid, grid_meta):
                _leave_contact(state, pressure, sinkage, i, s)
                continue
            delta, gx, gy, _gz, nx, ny, nz = ray_to_surface(
                px, py, pz, u3x, u3y, u3z, kind, params, grid, grid_meta)
            if delta != delta:
                raise ValueError("link_soil_wrench: the terrain returned a NaN sinkage "
                                 "(non-finite link pose or terrain data)")
            if delta <= 0.0 or u3x * nx + u3y * ny + u3z * nz < FACING_MIN:
                _leave_contact(state, pressure, sinkage, i, s)
                continue
            # velocity of the sub-area centre: v + ω × r
            vx = vel[i, 0] + wy * rz - wz * ry
            vy = vel[i, 1] + wz * rx - wx * rz
            vz = vel[i, 2] + wx * ry - wy * rx
            v_long = vx * u2x + vy * u2y + vz * u2z
            v_lat = vx * u1x + vy * u1y + vz * u1z
            delta_dot = -(vx * u3x + vy * u3y + vz * u3z)
            if state[i, s, S_IN_CONTACT] > 0.5:
                j_long = state[i, s, S_J_LONG] + v_long * dt
                j_lat = state[i, s, S_J_LAT] + v_lat * dt
            else:  # new contact: the shear displacement restarts from zero (Eq. 13)
                j_long = v_long * dt
                j_lat = v_lat * dt
            row = soil_table[soil_index_point(gx, gy, patches) if patches.shape[0] > 0 else 0]
            p, tau_long, tau_lat, z_keep = point_stresses(
                row, width_b, delta, delta_dot, j_long, j_lat, v_long, v_lat,
                state[i, s, S_Z_MAX])
            state[i, s, S_Z_MAX] = z_keep
            sinkage[i, s] = delta
            pressure[i, s] = p
            if p <= 0.0:  # rebound: parted from the soil while still below the surface
                state[i, s, S_J_LONG] = 0.0
                state[i, s, S_J_LAT] = 0.0
                state[i, s, S_IN_CONTACT] = 0.0
                continue
            state[i, s, S_J_LONG] = j_long
            state[i, s, S_J_LAT] = j_lat
            state[i, s, S_IN_CONTACT] = 1.0
            sx = sub_area * (p * u3x + tau_long * u2x + tau_lat * u1x)
            sy = sub_area * (p * u3y + tau_long * u2y + tau_lat * u1y)
            sz = sub_area * (p * u3z + tau_long * u2z + tau_lat * u1z)
            fx += sx
            fy += sy
            fz += sz
            mx += ry * sz - rz * sy
            my += rz * sx - rx * sz
            mz += rx * sy - ry * sx
        force[i, 0] = fx
        force[i, 1] = fy
        force[i, 2] = fz
        moment[i, 0] = mx
        moment[i, 1] = my
        moment[i, 2] = mz


#: while a sub-area stays in contact its own state holds its largest depth exactly; the soil
#: memory is brought up to date whenever that depth has grown by this much [m], and always
#: when the sub-area parts from the soil (writes cost ~0.4 µs per sub-area footprint)
MEMORY_WRITE_STEP = 5.0e-4


@njit(cache=True)
def _record_parting(field, state, i, s, x, y, e2x, e2y, sub_half, u1x, u1y, u2x, u2y,
                    soil_table, patches, width_b):
    """A sub-area that was carrying pressure parts: it leaves its largest depth, the rut it
    made and its shear displacement in the soil under it (see :mod:`.memory_law`).

    Called only for a sub-area in contact, and not inlined: a numba-inlined function that
    takes arrays increfs and decrefs each of them on every pass, which cost ~18 µs per soil
    evaluation over the ~250 sub-areas off the ground (measured)."""
    row = soil_table[soil_index_point(x, y, patches) if patches.shape[0] > 0 else 0]
    if int(row[F_LAW]) != LAW_FIRM:
        depth = state[i, s, S_Z_MAX]
        k = row[F_K_C] / width_b + row[F_K_PHI]
        sjx, sjy = shear_to_soil(state[i, s, S_J_LONG], state[i, s, S_J_LAT], u1x, u1y,
                                 u2x, u2y)
        write_footprint(field, x, y, e2x, e2y, sub_half[0], sub_half[1],
                        plastic_depth(row, k, depth), depth, sjx, sjy, True)


@njit(cache=True)
def link_soil_wrench_memory(pos, rot, vel, omega, sub_offsets, sub_area, sub_half, width_b,
                            soil_table, patches, kind, params, grid, grid_meta, dt, field,
                            state, force, moment, pressure, sinkage):
    """Soil forces on L links against the ground memory, in place (issue 12).

    As :func:`link_soil_wrench`, but the soil remembers (:mod:`.memory_law`): the point law
    reads the rut, the largest earlier depth and the shear displacement of the soil cell under
    each sub-area from ``field`` when the sub-area comes into contact: it starts from the
    soil's shear displacement (zero on fresh soil) instead of zero, on the soil's rut and
    largest depth. While it stays in contact its state carries them (``S_J_*``, ``S_Z_MAX``
    along the surface normal, exact): the soil under a link changes only by the link's own
    slip, over soil the same track has just loaded, so the field is not read again (this
    keeps the cost of an in-contact sub-area that of the plain law). Writes go over the
    sub-area's footprint: rut and largest depth whenever the depth has grown by
    ``MEMORY_WRITE_STEP`` beyond what was last written (``S_RECORDED``), and all of it when
    the sub-area parts.

    Extra parameters
    ----------------
    sub_half : float64[2]
        Half length (along u'2) and half width (along u'1) of a sub-area's footprint [m].
    field : GroundField
        The ground memory, read and written.

    Between two grips of the same passage (a sub-area that rises off the soil between road
    wheels and comes down again) the sub-area keeps integrating its slip (state ``LIFTED``)
    and grips again with that shear displacement, not the soil's: the track's displacement
    relative to the ground since it first met it, Wong's j = i·x along the whole contact
    (NTVPM). Reading the soil's instead would drop the slip made off the ground and rebuild
    the shear under every wheel wherever the soil does not spring back into contact. On
    soil never loaded it starts from zero as ever, and a sub-area that turns away from the
    ground (round the sprocket or idler) forgets it.

    ``sinkage`` is the depth below the original surface along u'3 (0 above the deformed
    surface); the depth to the deformed surface is ``sinkage`` minus the rut.
    """
    n_links = pos.shape[0]
    n_sub = sub_offsets.shape[0]
    # the field's arrays once, read with the last tile kept (read_cell takes the field: its
    # reference counts cost more than the read, ~140 reads a step of sub-areas in the rut)
    keys, slots, cells, inv_cell = field.keys, field.slots, field.cells, field.meta[M_INV_CELL]
    tile = np.empty(3, dtype=np.int64)
    tile[0] = NO_TILE
    for i in range(n_links):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        mx = 0.0
        my = 0.0
        mz = 0.0
        u1x, u1y, u1z = rot[i, 0, 0], rot[i, 1, 0], rot[i, 2, 0]
        u2x, u2y, u2z = rot[i, 0, 1], rot[i, 1, 1], rot[i, 2, 1]
        u3x, u3y, u3z = rot[i, 0, 2], rot[i, 1, 2], rot[i, 2, 2]
        wx, wy, wz = omega[i, 0], omega[i, 1], omega[i, 2]
        if not (math.isfinite(pos[i, 0] + pos[i, 1] + pos[i, 2] + u3x + u3y + u3z)
                and math.isfinite(vel[i, 0] + vel[i, 1] + vel[i, 2] + wx + wy + wz)):
            raise ValueError("link_soil_wrench: NaN or inf in a link's pose or velocity")
        force[i, 0] = 0.0
        force[i, 1] = 0.0
        force[i, 2] = 0.0
        moment[i, 0] = 0.0
        moment[i, 1] = 0.0
        moment[i, 2] = 0.0
        e2x, e2y = u2x, u2y  # footprint direction: the link's lengthwise axis, horizontal
        norm = math.sqrt(e2x * e2x + e2y * e2y)
        if norm > 1.0e-9:
            e2x /= norm
            e2y /= norm
        if not u3z > FACING_MIN:
            for s in range(n_sub):
                if state[i, s, S_IN_CONTACT] > 0.5:  # parting: the soil keeps its memory
                    _record_parting(field, state, i, s, pos[i, 0] + u2x * sub_offsets[s, 1],
                                    pos[i, 1] + u2y * sub_offsets[s, 1], e2x, e2y, sub_half,
                                    u1x, u1y, u2x, u2y, soil_table, patches, width_b)
                    tile[0] = NO_TILE  # a write may create tiles
                _leave_contact(state, pressure, sinkage, i, s)
            continue
        for s in range(n_sub):
            ox, oy, oz = sub_offsets[s, 0], sub_offsets[s, 1], sub_offsets[s, 2]
            rx = u1x * ox + u2x * oy + u3x * oz
            ry = u1y * ox + u2y * oy + u3y * oz
            rz = u1z * ox + u2z * oy + u3z * oz
            px = pos[i, 0] + rx
            py = pos[i, 1] + ry
            pz = pos[i, 2] + rz
            contact_state = state[i, s, S_IN_CONTACT]
            z_below, zx_below, zy_below = height_gradient(px, py, kind, params, grid,
                                                          grid_meta)
            gap = z_below - pz
            if contact_state <= 0.5 and (gap <= TOLERANCE or _above_rut(
                    px, py, gap, u3x, u3y, u3z, kind, params, keys, slots, cells, inv_cell,
                    tile)):
                # at or above the ground (the ray finds no sinkage, see _above_ground) or
                # surely above its rut: either way no contact, as the ray would find (not
                # parting, so the crossing is unused)
                delta, gx, gy, nx, ny, nz = 0.0, px, py, 0.0, 0.0, 1.0
            else:
                answered = False
                if zx_below == 0.0 and zy_below == 0.0:  # perhaps level: the ray's own
                    # arithmetic without its surface evaluations, where it is that
                    answered, delta, gx, gy, _gz, nx, ny, nz = ray_on_level(
                        px, py, pz, u3x, u3y, u3z, z_below, zx_below, zy_below, kind, params)
                if not answered:
                    delta, gx, gy, _gz, nx, ny, nz = ray_to_surface(
                        px, py, pz, u3x, u3y, u3z, kind, params, grid, grid_meta)
            if delta != delta:
                raise ValueError("link_soil_wrench: the terrain returned a NaN sinkage "
                                 "(non-finite link pose or terrain data)")
            facing = u3x * nx + u3y * ny + u3z * nz
            if delta <= 0.0 or facing < FACING_MIN:
                if contact_state > 0.5:  # parting: the soil keeps its memory
                    _record_parting(field, state, i, s, gx, gy, e2x, e2y, sub_half,
                                    u1x, u1y, u2x, u2y, soil_table, patches, width_b)
                    tile[0] = NO_TILE
                if contact_state > 0.0:  # off the soil between two grips
                    vx = vel[i, 0] + wy * rz - wz * ry
                    vy = vel[i, 1] + wz * rx - wx * rz
                    vz = vel[i, 2] + wx * ry - wy * rx
                    _lift(state, pressure, sinkage, i, s, (vx * u2x + vy * u2y + vz * u2z) * dt,
                          (vx * u1x + vy * u1y + vz * u1z) * dt)
                else:
                    _leave_contact(state, pressure, sinkage, i, s)
                continue
            along = 1.0 / facing  # depth along the surface normal -> along u'3
            in_contact = contact_state > 0.5
            vx = vel[i, 0] + wy * rz - wz * ry
            vy = vel[i, 1] + wz * rx - wx * rz
            vz = vel[i, 2] + wx * ry - wy * rx
            v_long = vx * u2x + vy * u2y + vz * u2z
            v_lat = vx * u1x + vy * u1y + vz * u1z
            delta_dot = -(vx * u3x + vy * u3y + vz * u3z)
            if in_contact:
                rut = 0.0  # its own rut: the unloading line reaches p = 0 there
                depth_v = state[i, s, S_Z_MAX]
                recorded = state[i, s, S_RECORDED]
                j_long = state[i, s, S_J_LONG] + v_long * dt
                j_lat = state[i, s, S_J_LAT] + v_lat * dt
            else:  # new contact: on the soil's rut and depth, from the soil's shear
                rut_v, depth_v, jx, jy = read_near_all(keys, slots, cells, inv_cell, gx, gy,
                                                       tile)
                rut = rut_v * along
                if delta <= rut:  # above the deformed surface
                    if contact_state > 0.0:
                        _lift(state, pressure, sinkage, i, s, v_long * dt, v_lat * dt)
                    else:
                        _leave_contact(state, pressure, sinkage, i, s)
                    continue
                recorded = depth_v
                if contact_state > 0.0 and depth_v > 0.0:  # gripping again: own j = i·x
                    j_long = state[i, s, S_J_LONG]
                    j_lat = state[i, s, S_J_LAT]
                else:
                    j_long, j_lat = shear_from_soil(jx, jy, u1x, u1y, u2x, u2y)
                j_long += v_long * dt
                j_lat += v_lat * dt
            row = soil_table[soil_index_point(gx, gy, patches) if patches.shape[0] > 0 else 0]
            p, tau_long, tau_lat, depth_new, rut_new = memory_point_stresses(
                row, width_b, delta, delta_dot, rut, depth_v * along, j_long, j_lat,
                v_long, v_lat)
            depth_new /= along
            state[i, s, S_Z_MAX] = depth_new
            if depth_new > recorded + MEMORY_WRITE_STEP:  # loaded deeper: tell the soil
                write_footprint(field, gx, gy, e2x, e2y, sub_half[0], sub_half[1],
                                rut_new / along, depth_new, 0.0, 0.0, False)
                tile[0] = NO_TILE
                recorded = depth_new
            state[i, s, S_RECORDED] = recorded
            if p <= 0.0:  # parted on rebound: the soil keeps its shear displacement
                if in_contact:  # parting: the soil keeps its memory
                    _record_parting(field, state, i, s, gx, gy, e2x, e2y, sub_half,
                                    u1x, u1y, u2x, u2y, soil_table, patches, width_b)
                    tile[0] = NO_TILE
                if contact_state > 0.0:
                    state[i, s, S_J_LONG] = j_long
                    state[i, s, S_J_LAT] = j_lat
                    _lift(state, pressure, sinkage, i, s, 0.0, 0.0)
                else:
                    _leave_contact(state, pressure, sinkage, i, s)
                sinkage[i, s] = delta
                continue
            sinkage[i, s] = delta
            pressure[i, s] = p
            state[i, s, S_J_LONG] = j_long
            state[i, s, S_J_LAT] = j_lat
            state[i, s, S_IN_CONTACT] = 1.0
            sx = sub_area * (p * u3x + tau_long * u2x + tau_lat * u1x)
            sy = sub_area * (p * u3y + tau_long * u2y + tau_lat * u1y)
            sz = sub_area * (p * u3z + tau_long * u2z + tau_lat * u1z)
            fx += sx
            fy += sy
            fz += sz
            mx += ry * sz - rz * sy
            my += rz * sx - rx * sz
            mz += rx * sy - ry * sx
        force[i, 0] = fx
        force[i, 1] = fy
        force[i, 2] = fz
        moment[i, 0] = mx
        moment[i, 1] = my
        moment[i, 2] = mz


def sub_area_layout(link_length: float, link_width: float, n_long: int, n_lat: int = 1,
                    face_offset: float = 0.0):
    """Centres and area of an n_long × n_lat grid of equal sub-areas on a link's ground face.

    Parameters
    ----------
    link_length : float
        Link length a along u'2 [m] (the pitch for a single-pin link).
    link_width : float
        Link width across the track, along u'1 [m].
    n_long, n_lat : int
        Sub-areas along and across the link (paper: 4 × 1).
    face_offset : float
        Position of the ground face along u'3 in the link frame [m] (negative: below the
        link origin).

    Returns
    -------
    offsets : numpy.ndarray
        float64[n_long·n_lat, 3] sub-area centres in the link frame [m].
    area : float
        Area of each sub-area [m²].
    """
    if n_long < 1 or n_lat < 1:
        raise ValueError(f"sub-area counts must be >= 1, got {n_long} x {n_lat}")
    if not (link_length > 0.0 and link_width > 0.0):
        raise ValueError(f"link size must be > 0, got {link_length} x {link_width} m")
    ys = (np.arange(n_long) + 0.5) / n_long * link_length - 0.5 * link_length
    xs = (np.arange(n_lat) + 0.5) / n_lat * link_width - 0.5 * link_width
    xx, yy = np.meshgrid(xs, ys, indexing="xy")
    offsets = np.column_stack([xx.ravel(), yy.ravel(), np.full(xx.size, face_offset)])
    return np.ascontiguousarray(offsets), link_length * link_width / (n_long * n_lat)


__all__ = [
    "FACING_MIN",
    "LIFTED",
    "N_SOIL_STATE",
    "S_IN_CONTACT",
    "S_J_LAT",
    "S_J_LONG",
    "S_RECORDED",
    "S_Z_MAX",
    "link_soil_wrench",
    "link_soil_wrench_memory",
    "sub_area_layout",
]
