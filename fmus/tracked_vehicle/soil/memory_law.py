"""Point laws against the ground memory, compiled; shared by both fidelities.

The soil under a contact point remembers (:mod:`..terrain.memory_kernel`): its rut (the
deformed surface), the largest depth it was loaded to, and its shear displacement. The laws
here turn that memory and the point's motion into stresses and the memory to keep.

Normal pressure (Wong, Theory of Ground Vehicles, 4th ed. 2008, §2.4, repetitive loading).
``depth`` is the point's depth below the original surface along the contact normal.

- Above the deformed surface (depth ≤ rut): no contact. Sinkage is measured to the current
  deformed surface, so a track in an old rut touches the soil only once it is below the rut.
- Beyond the largest earlier depth z_u: the virgin Bekker curve with its viscous term (paper
  Eq. 11), p = k·z^n + C·ż, and z_u grows with z.
- Below z_u: Wong's unloading–reloading line p = p_u − k_u (z_u − z) + C·ż
  (:func:`.laws.unloading_line`), elastic: it rises back to p_u at z_u. Its slope is Wong's
  fit k_u = k_0 + A_u z_u where that fit stays below the virgin curve, else the steepest of
  secant (n ≤ 1) and tangent (n > 1) (:func:`.laws.unloading_slope`): the cycle is then
  passive, and where the floor is active (low-n clays; Wong's sand fit with k_0 = 0 below
  z_u ≈ 24 mm, which is why LETE sand carries a small-sinkage k_0) the soil is elastic.
- The plastic part stays as rut: z_u − p_u/k_u, where the line reaches p = 0.
- A parked vehicle does not creep: once the load is steady it stands on the elastic line, and
  the viscous term vanishes with the rate.

Shear (Janosi–Hanamoto, paper Eq. 12–17) with the displacement j kept by the soil, in the world
X, Y axes (its direction frame); the point's lengthwise and lateral displacements are its
projections on the point's horizontal axes (:func:`shear_from_soil`), and they are stored back
the same way (:func:`shear_to_soil`). Rules:

- while a point stays in contact, j integrates its slip velocity (paper Eq. 13);
- where a point comes into contact on soil that has been sheared by a link ahead of it, it
  carries on from the soil's j; on soil never touched j starts from zero;
- a point that lifts between two road wheels and grips the soil it loaded again keeps the
  slip it made off the ground: its j integrates the slip velocity while it is off and it
  grips again with that j, the track's displacement relative to the ground since it first
  met it (Wong's j = i·x along the whole contact, NTVPM). Resuming from the soil's j instead
  dropped the slip made off the ground and rebuilt the shear under every wheel wherever
  the soil does not spring back into contact (measured: 2.1× the slip of the NTVPM shear
  integral on LETE sand that keeps its rut, ``bench_ground_memory.py thrust``);
- unloading: when the pressure falls to zero the soil keeps its j (shear deformation of soil is
  plastic: it does not spring back when the track lifts), so the next reload resumes on the
  same point of the shear curve, at the new pressure;
- reversal: j follows the displacement back (the stress falls continuously through zero along
  the shear curve, τ = −sign(j)·τ(|j|), see :mod:`.laws`). Chosen because it is the exact
  integral of the relative motion, keeps the stress continuous (no chatter at zero slip
  velocity) and lets a parked vehicle hold on a slope with a small j; its limitation is that
  it unloads along the soft loading curve, where real soil unloads stiffer (Masing-type
  hysteresis is not modelled);
- a new passage (a run started from a saved ground state) starts on fresh shear: rut and
  compaction are kept, j is cleared (:meth:`..terrain.ground_memory.GroundMemory.clear_shear`).
"""

from __future__ import annotations

import math
from pathlib import Path

from numba import njit

from ._numba_cache import install as _install_stamped_cache
from .laws import (
    firm_stresses,
    janosi_shear,
    pressure_slope,
    reloading_pressure,
    unloading_line,
    unloading_slope,
    virgin_pressure,
    virgin_pressure_slope,
)
from .parameters import (
    F_DAMPING,
    F_K_C,
    F_K_PHI,
    F_LAW,
    LAW_FIRM,
)

_install_stamped_cache(Path(__file__).parent)


@njit(cache=True, inline="always")
def plastic_depth(row, k, depth_max):
    """Rut left by loading to ``depth_max`` [m]: where the unloading line reaches p = 0."""
    if depth_max <= 0.0:
        return 0.0
    p_u, k_u = unloading_line(row, k, depth_max)
    return max(depth_max - p_u / k_u, 0.0)


@njit(cache=True, inline="always")
def memory_pressure(row, width_b, depth, depth_rate, rut, depth_max):
    """Normal pressure against the memory (virgin beyond ``depth_max``, Wong's line below).

    Parameters
    ----------
    row : float64[N_SOIL_FIELDS]
        Soil kernel row (a Bekker law; the firm law has no memory, see
        :func:`memory_point_stresses`).
    width_b : float
        Bekker width b [m].
    depth, depth_rate : float
        Depth of the point below the original surface along the contact normal [m] and its
        rate [m/s] (> 0 sinking).
    rut, depth_max : float
        The soil's rut depth and largest earlier depth, along the same normal [m].

    Returns
    -------
    p, depth_max_new, rut_new : float
        Pressure [Pa] (≥ 0) and the memory to keep [m].
    """
    if depth <= rut or depth <= 0.0:
        return 0.0, depth_max, rut
    k = row[F_K_C] / width_b + row[F_K_PHI]
    if depth >= depth_max:  # virgin loading: the rut deepens with the largest depth
        p_static = virgin_pressure(row, k, depth)
        depth_max = depth
        rut = max(rut, depth - p_static / unloading_slope(row, p_static, depth))
    else:
        p_static = reloading_pressure(row, k, depth_max, depth)[0]
    p = p_static + row[F_DAMPING] * depth_rate
    return max(p, 0.0), depth_max, rut


@njit(cache=True, inline="always")
def memory_pressure_slope(row, width_b, depth, depth_rate, rate_slope, rut, depth_max):
    """The pressure of :func:`memory_point_stresses` and its slope along a path.

    The pressure is the one :func:`memory_point_stresses` returns for the same depth, rate
    and memory (bit for bit; on firm ground the penalty law's); its derivative is taken along
    a path on which the rate changes with the depth at ``rate_slope`` (see
    :func:`~.laws.pressure_slope`).

    Parameters
    ----------
    row : float64[N_SOIL_FIELDS]
        Soil kernel row.
    width_b : float
        Bekker width b [m].
    depth, depth_rate : float
        Depth below the original surface [m] and its rate [m/s].
    rate_slope : float
        d(depth rate)/d(depth) along the path [1/s].
    rut, depth_max : float
        The soil's rut depth and largest earlier depth [m].

    Returns
    -------
    p, dp_ddepth : float
        Pressure [Pa] (≥ 0) and its derivative [Pa/m] (0 where the pressure is 0).
    """
    if int(row[F_LAW]) == LAW_FIRM:
        return pressure_slope(row, width_b, depth, depth_rate, rate_slope, 0.0)
    if depth <= rut or depth <= 0.0:
        return 0.0, 0.0
    k = row[F_K_C] / width_b + row[F_K_PHI]
    if depth >= depth_max:
        p_static, s_static = virgin_pressure_slope(row, k, depth)
    else:
        p_static, s_static = reloading_pressure(row, k, depth_max, depth)
    p = p_static + row[F_DAMPING] * depth_rate
    if p <= 0.0:
        return 0.0, 0.0
    return p, s_static + row[F_DAMPING] * rate_slope


@njit(cache=True, inline="always")
def _horizontal(ax, ay):
    norm = math.sqrt(ax * ax + ay * ay)
    if norm < 1.0e-12:
        return 0.0, 0.0
    return ax / norm, ay / norm


@njit(cache=True, inline="always")
def shear_from_soil(jx, jy, lx, ly, tx, ty):
    """The soil's shear displacement (world X, Y) as the point's (j_long, j_lat) [m].

    (tx, ty) and (lx, ly) are the point's lengthwise and lateral axes (any length; their
    horizontal directions are used).
    """
    ex, ey = _horizontal(tx, ty)
    fx, fy = _horizontal(lx, ly)
    return jx * ex + jy * ey, jx * fx + jy * fy


@njit(cache=True, inline="always")
def shear_to_soil(j_long, j_lat, lx, ly, tx, ty):
    """The point's (j_long, j_lat) [m] as the soil's displacement in world X, Y [m]."""
    ex, ey = _horizontal(tx, ty)
    fx, fy = _horizontal(lx, ly)
    return j_long * ex + j_lat * fx, j_long * ey + j_lat * fy


@njit(cache=True, inline="always")
def memory_point_stresses(row, width_b, depth, depth_rate, rut, depth_max, j_long, j_lat,
                          v_long, v_lat):
    """Stresses at a point against the memory.

    Parameters as :func:`memory_pressure`, plus the shear displacements ``j_long``, ``j_lat``
    [m] (already integrated to now, started from the soil's) and the slip velocities [m/s].

    Returns
    -------
    p, tau_long, tau_lat, depth_max_new, rut_new : float
        Pressure [Pa], shear stresses on the point along +u'2, +u'1 [Pa], memory to keep [m].
        On firm ground (law ``firm``) the surface does not deform: the memory is returned
        unchanged and the penalty contact applies.
    """
    if int(row[F_LAW]) == LAW_FIRM:
        p, tau_long, tau_lat, _ = firm_stresses(row, width_b, depth, depth_rate, j_long,
                                                j_lat, v_long, v_lat, 0.0)
        return p, tau_long, tau_lat, depth_max, rut
    p, depth_max_new, rut_new = memory_pressure(row, width_b, depth, depth_rate, rut,
                                                depth_max)
    if p <= 0.0:
        return 0.0, 0.0, 0.0, depth_max_new, rut_new
    tau_long, tau_lat = janosi_shear(row, p, j_long, j_lat)
    return p, tau_long, tau_lat, depth_max_new, rut_new


__all__ = [
    "memory_point_stresses",
    "memory_pressure",
    "memory_pressure_slope",
    "plastic_depth",
    "shear_from_soil",
    "shear_to_soil",
]
