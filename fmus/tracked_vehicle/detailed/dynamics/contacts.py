"""Track-link contacts with road wheels, idler and sprocket (penalty, regularised Coulomb).

Candidate pruning: a link is examined against a wheel only when its mass centre lies within
the wheel's reach (outer radius + link pitch); this is a 63 × 7 distance test per side, never
an all-pairs geometry search. Normal forces never pull (``N = max(0, k·δ + c·δ̇)``); friction
is ``μ·N·tanh(|v_t|/v_ε)`` opposite the tangential slip velocity.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ...rigid import apply_force, body_point, to_body, to_world, world_point_velocity


@njit(cache=True, inline="always")
def _penalty(w, lk, larm, vl, px, py, pz, nx, ny, nz, delta, k, c, mu, v_eps, h_over_m,
             r, v, ww, force, torque):
    """Normal + friction force of body ``w`` on link ``l`` at world point ``p``.

    ``n`` is the unit normal along which the link is pushed, ``delta`` > 0 the penetration.
    The friction's regularisation speed is ``max(v_ε, μ·N·h/m)`` (``h_over_m`` = internal
    step / effective contact mass): below it the regularised law is a viscous damper of
    rate μN/v, and an explicit step is only stable while ``h·μN/(v·m) ≤ 1``; without the
    floor a sticking contact rings at the Nyquist frequency with an amplitude of ~v_ε.
    Returns the normal force magnitude (0 when the contact would pull).
    """
    wax, way, waz, vwx, vwy, vwz = world_point_velocity(w, px, py, pz, r, v, ww)
    rx, ry, rz = vl[0] - vwx, vl[1] - vwy, vl[2] - vwz
    vn = rx * nx + ry * ny + rz * nz
    nf = k * delta - c * vn
    if nf <= 0.0:
        return 0.0
    tx, ty, tz = rx - vn * nx, ry - vn * ny, rz - vn * nz
    vt = np.sqrt(tx * tx + ty * ty + tz * tz)
    fx, fy, fz = nf * nx, nf * ny, nf * nz
    if vt > 1e-12:
        v_reg = max(v_eps, mu * nf * h_over_m)
        s = -mu * nf * np.tanh(vt / v_reg) / vt
        fx += s * tx
        fy += s * ty
        fz += s * tz
    apply_force(lk, larm[0], larm[1], larm[2], fx, fy, fz, force, torque)
    apply_force(w, wax, way, waz, -fx, -fy, -fz, force, torque)
    return nf


@njit(cache=True)
def wheel_contacts(wh_body, wh_side, wh_radius, wh_disc_offset, wh_disc_half_width,
                   wh_guide_free, wh_guide_radius, wh_k, wh_c, wh_mu, wh_k_guide, wh_c_guide,
                   wh_mu_guide, wh_reach,
                   side_lo, side_hi, link_cp, link_guide, v_eps, h_over_m,
                   r, rot, v, ww, force, torque, wheel_acc, pen):
    """Dual-disc wheels (road wheels, idler; sprocket for the guide only) on link faces.

    Each link carries contact points ``link_cp`` on its inner face; in the wheel frame
    (y = spin axis) a point inside a disc (|y − ±s| < half width) and inside its radius R
    penetrates by ``δ = R − ρ`` and is pushed radially out. The centre-guide horn tip
    ``link_guide`` is retained laterally by the inner disc faces (free half gap
    ``wh_guide_free``) while it is radially inside ``wh_guide_radius``.

    ``wheel_acc[w]`` accumulates the normal force the wheel exerts on the track (world);
    ``pen[0]`` receives the largest penetration [m]. Returns the contact elastic energy.
    """
    energy = 0.0
    ncp = link_cp.shape[0]
    cp_reach = 0.0
    for j in range(ncp):
        cp_reach = max(cp_reach, np.sqrt(link_cp[j, 0] ** 2 + link_cp[j, 1] ** 2
                                         + link_cp[j, 2] ** 2))
    for iw in range(wh_body.shape[0]):
        w = wh_body[iw]
        s = wh_side[iw]
        reach2 = wh_reach[iw] * wh_reach[iw]
        rad = wh_radius[iw]
        # a contact point with rho^2 at or beyond this is surely outside the radius: sqrt is
        # correctly rounded and monotone, so rho >= rad and delta <= 0 (its root is skipped)
        outside2 = rad * rad * (1.0 + 1.0e-12)
        for lk in range(side_lo[s], side_hi[s]):
            dx = r[lk, 0] - r[w, 0]
            dy = r[lk, 1] - r[w, 1]
            dz = r[lk, 2] - r[w, 2]
            if dx * dx + dy * dy + dz * dz > reach2:
                continue
            # link pose in the wheel frame once; contact points are then 9 flops each
            cx, cy, cz = to_body(w, rot, dx, dy, dz)
            if rad > 0.0 and np.sqrt(cx * cx + cz * cz) < rad + cp_reach:
                r00 = rot[w, 0, 0] * rot[lk, 0, 0] + rot[w, 1, 0] * rot[lk, 1, 0] \
                    + rot[w, 2, 0] * rot[lk, 2, 0]
                r01 = rot[w, 0, 0] * rot[lk, 0, 1] + rot[w, 1, 0] * rot[lk, 1, 1] \
                    + rot[w, 2, 0] * rot[lk, 2, 1]
                r02 = rot[w, 0, 0] * rot[lk, 0, 2] + rot[w, 1, 0] * rot[lk, 1, 2] \
                    + rot[w, 2, 0] * rot[lk, 2, 2]
                r10 = rot[w, 0, 1] * rot[lk, 0, 0] + rot[w, 1, 1] * rot[lk, 1, 0] \
                    + rot[w, 2, 1] * rot[lk, 2, 0]
                r11 = rot[w, 0, 1] * rot[lk, 0, 1] + rot[w, 1, 1] * rot[lk, 1, 1] \
                    + rot[w, 2, 1] * rot[lk, 2, 1]
                r12 = rot[w, 0, 1] * rot[lk, 0, 2] + rot[w, 1, 1] * rot[lk, 1, 2] \
                    + rot[w, 2, 1] * rot[lk, 2, 2]
                r20 = rot[w, 0, 2] * rot[lk, 0, 0] + rot[w, 1, 2] * rot[lk, 1, 0] \
                    + rot[w, 2, 2] * rot[lk, 2, 0]
                r21 = rot[w, 0, 2] * rot[lk, 0, 1] + rot[w, 1, 2] * rot[lk, 1, 1] \
                    + rot[w, 2, 2] * rot[lk, 2, 1]
                r22 = rot[w, 0, 2] * rot[lk, 0, 2] + rot[w, 1, 2] * rot[lk, 1, 2] \
                    + rot[w, 2, 2] * rot[lk, 2, 2]
                for j in range(ncp):
                    s0, s1, s2 = link_cp[j, 0], link_cp[j, 1], link_cp[j, 2]
                    qy = cy + r10 * s0 + r11 * s1 + r12 * s2
                    if abs(abs(qy) - wh_disc_offset[iw]) >= wh_disc_half_width[iw]:
                        continue
                    qx = cx + r00 * s0 + r01 * s1 + r02 * s2
                    qz = cz + r20 * s0 + r21 * s1 + r22 * s2
                    rho2 = qx * qx + qz * qz
                    if rho2 >= outside2:
                        continue
                    rho = np.sqrt(rho2)
                    delta = rad - rho
                    if delta <= 0.0 or rho < 1e-9:
                        continue
                    lax, lay, laz, px, py, pz, vlx, vly, vlz = body_point(
                        lk, s0, s1, s2, r, rot, v, ww)
                    nx, ny, nz = to_world(w, rot, qx / rho, 0.0, qz / rho)
                    nf = _penalty(w, lk, (lax, lay, laz), (vlx, vly, vlz), px, py, pz,
                                  nx, ny, nz, delta, wh_k[iw], wh_c[iw], wh_mu[iw], v_eps,
                                  h_over_m, r, v, ww, force, torque)
                    wheel_acc[iw, 0] += nf * nx
                    wheel_acc[iw, 1] += nf * ny
                    wheel_acc[iw, 2] += nf * nz
                    energy += 0.5 * wh_k[iw] * delta * delta
                    if delta > pen[0]:
                        pen[0] = delta
            if wh_k_guide[iw] <= 0.0:
                continue
            lax, lay, laz, px, py, pz, vlx, vly, vlz = body_point(
                lk, link_guide[0], link_guide[1], link_guide[2], r, rot, v, ww)
            qx, qy, qz = to_body(w, rot, px - r[w, 0], py - r[w, 1], pz - r[w, 2])
            excess = abs(qy) - wh_guide_free[iw]
            if excess <= 0.0 or np.sqrt(qx * qx + qz * qz) >= wh_guide_radius[iw]:
                continue
            sgn = 1.0 if qy > 0.0 else -1.0
            nx, ny, nz = to_world(w, rot, 0.0, -sgn, 0.0)
            nf = _penalty(w, lk, (lax, lay, laz), (vlx, vly, vlz), px, py, pz,
                          nx, ny, nz, excess, wh_k_guide[iw], wh_c_guide[iw], wh_mu_guide[iw],
                          v_eps, h_over_m, r, v, ww, force, torque)
            energy += 0.5 * wh_k_guide[iw] * excess * excess
    return energy


@njit(cache=True)
def sprocket_contacts(sp_body, n_teeth, sp_phase, arc_centre_radius, arc_radius,
                      tip_radius, pin_radius, rings, engage_half_width, sp_k, sp_c, sp_mu,
                      sp_reach,
                      side_lo, side_hi, link_pin, v_eps, h_over_m, r, rot, v, ww, force,
                      torque,
                      sp_acc, pen):
    """Sprocket teeth on the link pins (2-D in the sprocket plane, friction in 3-D).

    Tooth gaps are concave arcs of radius ``arc_radius`` centred on ``arc_centre_radius`` at
    angles ``phase + 2πk/N``; the tooth material lies inside the tip circle and outside the
    gap circles. A pin (sleeve radius ``pin_radius``) is pushed out of the material along the
    shortest way: off the gap arc toward the gap centre, off the tip circle radially, or off
    the gap-mouth corner. A pin overloaded tangentially therefore slides up the flank and
    over the tip (tooth climbing) and can ride on the tip circle. Each pin engagement point
    ``link_pin[j]`` (link frame, on the front pin axis) meets the gear ring whose lateral
    offset ``rings[i]`` it lies within ``engage_half_width`` of.

    ``sp_acc[s]`` accumulates the drive torque the teeth take from the chain [N·m].
    Returns the contact elastic energy.
    """
    energy = 0.0
    dphi = 2.0 * np.pi / n_teeth
    rc = arc_centre_radius
    ra = arc_radius
    rt = tip_radius
    cb = (rt * rt + rc * rc - ra * ra) / (2.0 * rt * rc)
    beta = np.arccos(min(1.0, max(-1.0, cb)))
    reach2 = sp_reach * sp_reach
    for s in range(sp_body.shape[0]):
        b = sp_body[s]
        for lk in range(side_lo[s], side_hi[s]):
            dx = r[lk, 0] - r[b, 0]
            dy = r[lk, 1] - r[b, 1]
            dz = r[lk, 2] - r[b, 2]
            if dx * dx + dy * dy + dz * dz > reach2:
                continue
            for jp in range(link_pin.shape[0]):
                lax, lay, laz, px, py, pz, vlx, vly, vlz = body_point(
                    lk, link_pin[jp, 0], link_pin[jp, 1], link_pin[jp, 2], r, rot, v, ww)
                qx, qy, qz = to_body(b, rot, px - r[b, 0], py - r[b, 1], pz - r[b, 2])
                on_ring = False
                for ir in range(rings.shape[0]):
                    if abs(qy - rings[ir]) < engage_half_width:
                        on_ring = True
                if not on_ring:
                    continue
                rho = np.sqrt(qx * qx + qz * qz)
                phi = np.arctan2(qz, qx)
                kk = np.floor((phi - sp_phase[s]) / dphi + 0.5)
                phik = sp_phase[s] + kk * dphi
                cx, cz = rc * np.cos(phik), rc * np.sin(phik)
                ex, ez = qx - cx, qz - cz
                en = np.sqrt(ex * ex + ez * ez)
                if en < 1e-12:
                    continue
                psi = phi - phik
                corner = False
                if en < ra:
                    # pin centre inside the gap circle: the concave arc, where it is material
                    ax_, az_ = cx + ra * ex / en, cz + ra * ez / en
                    if ax_ * ax_ + az_ * az_ < rt * rt:
                        delta = en + pin_radius - ra
                        n0, n2 = -ex / en, -ez / en
                    else:
                        corner = True
                elif rho < rt:
                    # centre inside the tooth (deep overload): shortest way out
                    d_arc = en - ra + pin_radius
                    d_tip = rt - rho + pin_radius
                    if d_arc < d_tip:
                        delta = d_arc
                        n0, n2 = -ex / en, -ez / en
                    else:
                        delta = d_tip
                        n0, n2 = qx / rho, qz / rho
                elif abs(psi) > beta:
                    # riding over the tooth tip
                    delta = rt + pin_radius - rho
                    n0, n2 = qx / rho, qz / rho
                else:
                    corner = True
                if corner:
                    sg = 1.0 if psi > 0.0 else -1.0
                    kx, kz = rt * np.cos(phik + sg * beta), rt * np.sin(phik + sg * beta)
                    gx, gz = qx - kx, qz - kz
                    gn = np.sqrt(gx * gx + gz * gz)
                    if gn < 1e-12:
                        continue
                    delta = pin_radius - gn
                    n0, n2 = gx / gn, gz / gn
                if delta <= 0.0:
                    continue
                nx, ny, nz = to_world(b, rot, n0, 0.0, n2)
                nf = _penalty(b, lk, (lax, lay, laz), (vlx, vly, vlz), px, py, pz,
                              nx, ny, nz, delta, sp_k, sp_c, sp_mu, v_eps, h_over_m,
                              r, v, ww, force, torque)
                # moment of the normal force about the spin axis (y): the tooth reaction
                sp_acc[s] += -nf * (qz * n0 - qx * n2)
                energy += 0.5 * sp_k * delta * delta
                if delta > pen[0]:
                    pen[0] = delta
    return energy
