"""Joint and spring force elements: compliant bushings, rotational and translational
spring-dampers, lookup tables.

Each kernel loops over all instances of its element kind and adds forces (world axes) and
torques (world axes, about the mass centre) into ``force``/``torque``. It returns the
elastic energy it stores so the energy check (:func:`.system.energy`) uses the same code.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ...rigid import apply_force, body_point, to_world


@njit(cache=True)
def table_eval(tab_x, tab_y, tab_off, t, x):
    """Piecewise-linear table ``t`` at ``x``, linear extrapolation beyond both ends."""
    lo = tab_off[t]
    hi = tab_off[t + 1] - 1
    if hi == lo:
        return tab_y[lo]
    j = lo
    if x <= tab_x[lo]:
        j = lo
    elif x >= tab_x[hi]:
        j = hi - 1
    else:
        a, b = lo, hi
        while b - a > 1:
            m = (a + b) // 2
            if tab_x[m] <= x:
                a = m
            else:
                b = m
        j = a
    s = (tab_y[j + 1] - tab_y[j]) / (tab_x[j + 1] - tab_x[j])
    return tab_y[j] + s * (x - tab_x[j])


@njit(cache=True)
def table_integral(tab_x, tab_y, tab_off, t, x):
    """∫₀ˣ table(ξ) dξ, trapezoidal rule on 64 panels (energy diagnostics only)."""
    n = 64
    s = 0.0
    dx = x / n
    for k in range(n):
        a = table_eval(tab_x, tab_y, tab_off, t, k * dx)
        b = table_eval(tab_x, tab_y, tab_off, t, (k + 1) * dx)
        s += 0.5 * (a + b) * dx
    return s


@njit(cache=True)
def bushings(body, pa, pb, k, c, free, r, rot, v, ww, force, torque, acc, stretch):
    """Compliant point joints: for each element two point pairs, ``F = k·δ + c·δ̇``.

    Two coincident point pairs on a common axis make a revolute joint (rotation about the
    axis is free, all else stiff): this is the track pin, the road-arm pivot, the wheel and
    sprocket hubs. ``free[e]`` (body-a axes, zero = none) removes one translation so the
    element becomes a cylindrical/prismatic guide (idler tensioner carrier).

    ``acc[e]`` accumulates the force on body a (world) for the time averaged outputs;
    ``stretch[e]`` receives the largest point separation [m].
    Returns the elastic energy [J].
    """
    energy = 0.0
    for e in range(body.shape[0]):
        a = body[e, 0]
        b = body[e, 1]
        # most elements (every pin) have no free direction: their projection would subtract
        # zeros, so it is skipped (the same values, for finite separations)
        guided = free[e, 0] != 0.0 or free[e, 1] != 0.0 or free[e, 2] != 0.0
        ux, uy, uz = 0.0, 0.0, 0.0  # the free direction, world: only a guide reads it
        if guided:
            ux, uy, uz = to_world(a, rot, free[e, 0], free[e, 1], free[e, 2])
        smax = 0.0
        for j in range(2):
            aax, aay, aaz, pax, pay, paz, vax, vay, vaz = body_point(
                a, pa[e, j, 0], pa[e, j, 1], pa[e, j, 2], r, rot, v, ww)
            bax, bay, baz, pbx, pby, pbz, vbx, vby, vbz = body_point(
                b, pb[e, j, 0], pb[e, j, 1], pb[e, j, 2], r, rot, v, ww)
            dx, dy, dz = pbx - pax, pby - pay, pbz - paz
            dvx, dvy, dvz = vbx - vax, vby - vay, vbz - vaz
            if guided:
                du = dx * ux + dy * uy + dz * uz
                dvu = dvx * ux + dvy * uy + dvz * uz
                dx -= du * ux
                dy -= du * uy
                dz -= du * uz
                dvx -= dvu * ux
                dvy -= dvu * uy
                dvz -= dvu * uz
            fx = k[e] * dx + c[e] * dvx
            fy = k[e] * dy + c[e] * dvy
            fz = k[e] * dz + c[e] * dvz
            apply_force(a, aax, aay, aaz, fx, fy, fz, force, torque)
            apply_force(b, bax, bay, baz, -fx, -fy, -fz, force, torque)
            acc[e, 0] += fx
            acc[e, 1] += fy
            acc[e, 2] += fz
            d2 = dx * dx + dy * dy + dz * dz
            energy += 0.5 * k[e] * d2
            if d2 > smax:
                smax = d2
        stretch[e] = np.sqrt(smax)
    return energy


@njit(cache=True)
def relative_angle(e, body, axis, ua, ub, rot, ww):
    """Angle of body b relative to body a about the axis, and its rate.

    ``axis``/``ua`` are body-a vectors (``ua`` ⟂ axis), ``ub`` a body-b vector that
    coincides with ``ua`` at zero angle. Returns ``(θ, θ̇, ex, ey, ez)`` with the world
    axis ``e``; θ from atan2 so it is exact for any size up to ±π.
    """
    a = body[e, 0]
    b = body[e, 1]
    ex, ey, ez = to_world(a, rot, axis[e, 0], axis[e, 1], axis[e, 2])
    xa, ya, za = to_world(a, rot, ua[e, 0], ua[e, 1], ua[e, 2])
    xb, yb, zb = to_world(b, rot, ub[e, 0], ub[e, 1], ub[e, 2])
    cx = ya * zb - za * yb
    cy = za * xb - xa * zb
    cz = xa * yb - ya * xb
    th = np.arctan2(cx * ex + cy * ey + cz * ez, xa * xb + ya * yb + za * zb)
    thd = (ww[b, 0] - ww[a, 0]) * ex + (ww[b, 1] - ww[a, 1]) * ey + (ww[b, 2] - ww[a, 2]) * ez
    return th, thd, ex, ey, ez


@njit(cache=True)
def rsda(body, axis, ua, ub, t0, k, c, fric, wreg, table, lo, hi, klo, khi, cstop,
         tab_x, tab_y, tab_off, rot, ww, torque, extra, angle, rate, with_energy):
    """Rotational spring-dampers about a joint axis (torsion bars, bump stops, pin RSDA).

    Torque on body b about the axis (reaction on a):
    ``T = −(T0 + k·θ) − c·θ̇ − T_f·tanh(θ̇/ω_ε)``; with ``table[e] ≥ 0`` the spring part
    ``T0 + k·θ`` is the table's value at θ instead. Bump stops act one-sided beyond
    ``lo``/``hi`` (rebound/jounce penalty ``klo``/``khi``, damping ``cstop``, never
    pulling). ``extra[e]`` is a torque from a user element. ``angle``/``rate`` receive θ,
    θ̇. Returns elastic energy (table springs only when ``with_energy``: their integral
    costs 128 table look-ups).
    """
    energy = 0.0
    for e in range(body.shape[0]):
        th, thd, ex, ey, ez = relative_angle(e, body, axis, ua, ub, rot, ww)
        angle[e] = th
        rate[e] = thd
        if table[e] >= 0:
            spring = table_eval(tab_x, tab_y, tab_off, table[e], th)
            if with_energy:
                energy += table_integral(tab_x, tab_y, tab_off, table[e], th)
        else:
            spring = t0[e] + k[e] * th
            energy += t0[e] * th + 0.5 * k[e] * th * th
        tq = -spring - c[e] * thd + extra[e]
        if fric[e] > 0.0:
            tq -= fric[e] * np.tanh(thd / wreg[e])
        if th > hi[e]:
            s = -khi[e] * (th - hi[e]) - cstop[e] * thd
            if s < 0.0:
                tq += s
            energy += 0.5 * khi[e] * (th - hi[e]) ** 2
        elif th < lo[e]:
            s = -klo[e] * (th - lo[e]) - cstop[e] * thd
            if s > 0.0:
                tq += s
            energy += 0.5 * klo[e] * (th - lo[e]) ** 2
        a = body[e, 0]
        b = body[e, 1]
        torque[b, 0] += tq * ex
        torque[b, 1] += tq * ey
        torque[b, 2] += tq * ez
        torque[a, 0] -= tq * ex
        torque[a, 1] -= tq * ey
        torque[a, 2] -= tq * ez
    return energy


@njit(cache=True)
def tsda(body, pa, pb, f0, k, l0, c, table, tab_x, tab_y, tab_off, r, rot, v, ww,
         force, torque, extra, length, rate):
    """Translational spring-dampers between two body points (dampers, tensioner).

    Force on b along the unit vector a -> b (positive pushes apart):
    ``f = −(F0 + k·(L − L0)) − c·L̇ − table(L̇) + extra`` (``table[e] ≥ 0``: a damper's
    force-velocity curve). ``length``/``rate`` receive L, L̇. Returns elastic energy.
    """
    energy = 0.0
    for e in range(body.shape[0]):
        a = body[e, 0]
        b = body[e, 1]
        aax, aay, aaz, pax, pay, paz, vax, vay, vaz = body_point(
            a, pa[e, 0], pa[e, 1], pa[e, 2], r, rot, v, ww)
        bax, bay, baz, pbx, pby, pbz, vbx, vby, vbz = body_point(
            b, pb[e, 0], pb[e, 1], pb[e, 2], r, rot, v, ww)
        dx, dy, dz = pbx - pax, pby - pay, pbz - paz
        ln = np.sqrt(dx * dx + dy * dy + dz * dz)
        nx, ny, nz = dx / ln, dy / ln, dz / ln
        ld = (vbx - vax) * nx + (vby - vay) * ny + (vbz - vaz) * nz
        length[e] = ln
        rate[e] = ld
        f = -(f0[e] + k[e] * (ln - l0[e])) - c[e] * ld + extra[e]
        if table[e] >= 0:
            f -= table_eval(tab_x, tab_y, tab_off, table[e], ld)
        energy += f0[e] * (ln - l0[e]) + 0.5 * k[e] * (ln - l0[e]) ** 2
        apply_force(b, bax, bay, baz, f * nx, f * ny, f * nz, force, torque)
        apply_force(a, aax, aay, aaz, -f * nx, -f * ny, -f * nz, force, torque)
    return energy
