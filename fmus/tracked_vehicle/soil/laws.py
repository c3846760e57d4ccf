"""Point soil laws: normal pressure and shear stresses at one contact point, compiled.

Built-in laws (selected by the law code ``F_LAW`` in each soil's kernel row):

``bekker`` (paper Eq. 11–17)
    p = (k_c/b + k_φ) Δ^n + C Δ̇ for Δ > 0 and p > 0, else 0 (the zero-pressure rebound rule:
    on rebound the viscous term opposes the Bekker term, so the link parts from the soil while
    still geometrically below the surface). Janosi–Hanamoto shear lengthwise and sideways,
    τ = (c + p tan φ)(1 − e^(−|j|/K)), with K_L across the link.
``repetitive`` (the paper's "alternative correlation"; Wong, Theory of Ground Vehicles, §2.4)
    Virgin Bekker curve beyond the largest sinkage z_u reached in this contact; below it,
    unloading and reloading follow the line p = p_u − k_u (z_u − Δ), k_u = k_0 + A_u z_u, with
    p_u the virgin pressure at z_u. The line is kept at or below the virgin curve by the floor
    k_u ≥ max(1, n)·p_u/z_u (a steeper line than the secant for n ≤ 1, than the tangent for
    n > 1): an unloading path above the loading envelope is not physical and would return more
    work than loading put in (:func:`unloading_slope`). Wong's sand fit with k_0 = 0 meets it
    on LETE sand only for z_u ≥ 24 mm; the library's LETE sand therefore carries a
    small-sinkage stiffness k_0 (``soils.toml``). On low-n clays the floor is active and the
    soil is elastic.
    Same viscous term and Janosi shear as ``bekker``.

Both Bekker laws take an optional linear toe (``toe_stiffness`` k_toe, 0 = off): where
k_toe·Δ < k Δ^n (only near Δ = 0 and only for n < 1) the virgin pressure is k_toe·Δ, which bounds
the tangent stiffness by k_toe; see :class:`~.parameters.SoilParameters`.
``firm``
    Hard road: penalty pressure p = k_f Δ + c_f Δ̇ (never pulling) with regularised isotropic
    Coulomb friction |τ| = μ p tanh(|v_t|/v_ε) opposing the tangential slip velocity v_t.

Sign of the Janosi shear. The paper's Eq. 14 writes F = −sign(v) τ a b with v the current slip
velocity. That switches the full stress at v = 0: the force chatters whenever the slip
velocity crosses zero and a quasi-static rig (v → 0) is ill-posed. Here the stress follows the
sign of the accumulated shear displacement j (j is itself the integral of the slip velocity,
Eq. 13): τ_signed = −sign(j) τ(|j|). For monotonic slip — the case the law was measured for —
sign(j) = sign(v) and both forms agree; at reversal the stress falls continuously through zero
instead of jumping. It is not a hysteresis model: the stress retraces the same curve when j
shrinks (noted as a limitation).

Adding a law
------------
A law is one ``@njit`` point function plus one branch in :func:`point_stresses`:

1. add a code ``LAW_MYLAW`` and its name in ``parameters.LAW_CODES``, and its parameters as
   fields of :class:`~.parameters.SoilParameters` (with validation) and kernel-row indices;
2. write ``@njit(cache=True) def mylaw_stresses(row, width_b, delta, delta_dot, j_long,
   j_lat, v_long, v_lat, z_max) -> (p, tau_long, tau_lat, z_max_new)`` with the conventions
   below, and dispatch to it in :func:`point_stresses`;
3. it is then used by :func:`~.link_force.link_soil_wrench`, the rigs and
   :class:`CompiledLaw` without further change; test it against a closed form.

Conventions of a point law: ``delta`` [m] sinkage along the link normal (> 0 below the
surface), ``delta_dot`` [m/s] its rate, ``j_long``/``j_lat`` [m] shear displacements already
integrated to the current time, ``v_long``/``v_lat`` [m/s] slip velocities of the point along
u'2/u'1, ``z_max`` [m] the largest sinkage kept in the state. Returns the normal pressure
``p`` ≥ 0 [Pa] pushing the link out along u'3, the shear stresses on the link along +u'2 and
+u'1 [Pa] (opposing the slip), and the ``z_max`` to keep.

The Python-level :class:`SoilLaw` protocol (``stresses`` on numpy arrays) is what rigs, tests
and users call; :class:`CompiledLaw` implements it for every built-in law by running the same
compiled point law, so there is one implementation of each law.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple, Protocol

import numpy as np
from numba import njit

from ..errors import ParameterError
from ._numba_cache import install as _install_stamped_cache
from .parameters import (
    F_COHESION,
    F_DAMPING,
    F_FIRM_DAMPING,
    F_FIRM_MU,
    F_FIRM_STIFFNESS,
    F_FIRM_V_EPS,
    F_K_C,
    F_K_LATERAL,
    F_K_PHI,
    F_K_SHEAR,
    F_LAW,
    F_N,
    F_TAN_PHI,
    F_TOE_STIFFNESS,
    F_UNLOAD_AU,
    F_UNLOAD_K0,
    LAW_FIRM,
    LAW_REPETITIVE,
    SoilParameters,
)

# Recompile when parameters.py (the kernel-row layout) changes, not only this file.
_install_stamped_cache(Path(__file__).parent)


@njit(cache=True, inline="always")
def virgin_pressure(row, k, delta):
    """Bekker virgin pressure k Δ^n [Pa] (Δ > 0), with the optional linear toe for n < 1."""
    n = row[F_N]
    p = k * delta**n
    k_toe = row[F_TOE_STIFFNESS]
    if k_toe > 0.0 and n < 1.0 and k_toe * delta < p:  # below (k/k_toe)^(1/(1-n))
        return k_toe * delta
    return p


@njit(cache=True, inline="always")
def virgin_pressure_slope(row, k, delta):
    """:func:`virgin_pressure` [Pa] (the same value, bit for bit) and its slope dp/dΔ [Pa/m]
    (Δ > 0), from the one power: n k Δ^n / Δ on the curve, k_toe on the toe."""
    n = row[F_N]
    p = k * delta**n
    k_toe = row[F_TOE_STIFFNESS]
    if k_toe > 0.0 and n < 1.0 and k_toe * delta < p:
        return k_toe * delta, k_toe
    return p, n * p / delta


@njit(cache=True, inline="always")
def pressure_slope(row, width_b, delta, delta_dot, rate_slope, z_max):
    """The normal pressure of :func:`point_stresses` and its slope along a path.

    For a root finder on the depth (the super-element's string points): the pressure is the
    one :func:`point_stresses` returns for the same arguments, bit for bit, and its
    derivative is taken along a path on which the sinkage rate changes with the sinkage at
    ``rate_slope``, so that no second power is needed for it.

    Parameters
    ----------
    row : float64[N_SOIL_FIELDS]
        Soil kernel row.
    width_b : float
        Bekker width b [m].
    delta, delta_dot : float
        Sinkage [m] and its rate [m/s].
    rate_slope : float
        dΔ̇/dΔ along the path [1/s].
    z_max : float
        Largest sinkage of the contact [m] (the repetitive law's unloading line).

    Returns
    -------
    p, dp_ddelta : float
        Pressure [Pa] (≥ 0) and its derivative [Pa/m] (0 where the pressure is 0).
    """
    if delta <= 0.0:
        return 0.0, 0.0
    code = int(row[F_LAW])
    if code == LAW_FIRM:
        p = row[F_FIRM_STIFFNESS] * delta + row[F_FIRM_DAMPING] * delta_dot
        slope = row[F_FIRM_STIFFNESS] + row[F_FIRM_DAMPING] * rate_slope
    else:
        k = row[F_K_C] / width_b + row[F_K_PHI]
        if code == LAW_REPETITIVE and delta < z_max:
            p_static, s_static = reloading_pressure(row, k, z_max, delta)
        else:
            p_static, s_static = virgin_pressure_slope(row, k, delta)
        p = p_static + row[F_DAMPING] * delta_dot
        slope = s_static + row[F_DAMPING] * rate_slope
    if p <= 0.0:
        return 0.0, 0.0
    return p, slope


@njit(cache=True, inline="always")
def janosi_shear(row, p, j_long, j_lat):
    """Janosi–Hanamoto shear stresses on the link along +u'2 and +u'1 [Pa].

    Parameters
    ----------
    row : float64[N_SOIL_FIELDS]
        Soil kernel row.
    p : float
        Normal pressure [Pa], ≥ 0.
    j_long, j_lat : float
        Shear displacements along u'2 and u'1 [m].
    """
    tau_max = row[F_COHESION] + p * row[F_TAN_PHI]
    tau_long = 0.0
    tau_lat = 0.0
    if j_long != 0.0:
        tau_long = -math.copysign(tau_max * (1.0 - math.exp(-abs(j_long) / row[F_K_SHEAR])),
                                  j_long)
    if j_lat != 0.0:
        tau_lat = -math.copysign(tau_max * (1.0 - math.exp(-abs(j_lat) / row[F_K_LATERAL])),
                                 j_lat)
    return tau_long, tau_lat


@njit(cache=True, inline="always")
def _janosi_and_step(tau_max, j, dj, k_shear):
    """Janosi's stress [Pa] at the shear displacement j and at j + dj [m] (one direction;
    dj > 0), the second from the first's exponential where both lie on one side of 0 and
    dj / K < 1e-3: e^(−|j + dj|/K) = e^(−|j|/K) e^(∓dj/K), the second factor by its Taylor
    series to the fourth power (the fifth, (1e-3)^5 / 120, lies below double precision)."""
    if j == 0.0:
        tau = 0.0
        e = 1.0
    else:
        e = math.exp(-abs(j) / k_shear)
        tau = -math.copysign(tau_max * (1.0 - e), j)
    j2 = j + dj
    if j2 == 0.0:
        return tau, 0.0
    if j != 0.0 and (j > 0.0) == (j2 > 0.0) and dj < 1.0e-3 * k_shear:
        r = math.copysign(dj, j) / k_shear
        f = 1.0 - r * (1.0 - r * (0.5 - r * (1.0 / 6.0 - r * (1.0 / 24.0))))
        return tau, -math.copysign(tau_max * (1.0 - e * f), j2)
    return tau, -math.copysign(tau_max * (1.0 - math.exp(-abs(j2) / k_shear)), j2)


@njit(cache=True, inline="always")
def janosi_shear_step(row, p, j_long, j_lat, dj):
    """:func:`janosi_shear` at (j_long, j_lat) (the same values, bit for bit) and at
    (j_long + dj, j_lat + dj) (to rounding), with one exponential a direction: for a
    finite-difference slope of the shear in the slip (the super-element's implicit shear).

    Parameters
    ----------
    row : float64[N_SOIL_FIELDS]
        Soil kernel row.
    p : float
        Normal pressure [Pa], ≥ 0.
    j_long, j_lat : float
        Shear displacements along u'2 and u'1 [m].
    dj : float
        The step of both [m], > 0.

    Returns
    -------
    tau_long, tau_lat, tau_long_step, tau_lat_step : float
        The stresses at the displacements and at the stepped ones [Pa].
    """
    tau_max = row[F_COHESION] + p * row[F_TAN_PHI]
    tau_l, tau_l2 = _janosi_and_step(tau_max, j_long, dj, row[F_K_SHEAR])
    tau_t, tau_t2 = _janosi_and_step(tau_max, j_lat, dj, row[F_K_LATERAL])
    return tau_l, tau_t, tau_l2, tau_t2


@njit(cache=True, inline="always")
def bekker_stresses(row, width_b, delta, delta_dot, j_long, j_lat, v_long, v_lat, z_max):
    """Bekker pressure with viscous term (Eq. 11) and Janosi shear (Eq. 12–17)."""
    if delta <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    k = row[F_K_C] / width_b + row[F_K_PHI]
    p = virgin_pressure(row, k, delta) + row[F_DAMPING] * delta_dot
    z_keep = max(z_max, delta)
    if p <= 0.0:
        return 0.0, 0.0, 0.0, z_keep
    tau_long, tau_lat = janosi_shear(row, p, j_long, j_lat)
    return p, tau_long, tau_lat, z_keep


@njit(cache=True, inline="always")
def unloading_slope(row, p_u, z_max):
    """Slope k_u [Pa/m] of Wong's unloading–reloading line from (z_max, p_u), z_max > 0.

    Wong's fit k_u = k_0 + A_u z_max (Theory of Ground Vehicles, 4th ed., §2.4), floored at
    max(1, n)·p_u/z_max. Why the floor: the virgin curve is the soil's state boundary (no
    state lies above the normal-compression curve in the p–z plane), so the line must stay
    below it on [rut, z_max]. For n ≤ 1 the curve is concave and lies above its chord, so a
    line steeper than the secant p_u/z_max suffices; for n > 1 it is convex and the line must
    be at least as steep as its tangent n·p_u/z_max. Below the virgin curve the cycle is
    passive — the line returns p_u²/(2 k_u) ≤ p_u z_max/(n+1), the work of loading — and the
    rut z_max − p_u/k_u is ≥ 0. Wong's linear fit with k_0 = 0 goes to k_u → 0 as z_max → 0,
    which no soil does: extrapolated below the sinkages it was fitted at it would make the
    soil an energy source (LETE sand below z_max ≈ 24 mm: at the M113's 3.6 mm the fit gives
    1.8 MN/m³ against a secant of 18 MN/m³; the line would lie above the virgin curve, reach
    the original surface still at 0.9 p_u and return 1.7× the work of loading on the way).
    There the floor is active and the line is the chord: elastic, no rut, and the cycle
    keeps (1 − n)/2 of the work of first loading (10.5 % for LETE sand).
    """
    k_u = row[F_UNLOAD_K0] + row[F_UNLOAD_AU] * z_max
    return max(k_u, max(1.0, row[F_N]) * p_u / z_max)


@njit(cache=True, inline="always")
def unloading_line(row, k, z_max):
    """Wong's unloading–reloading line below the largest sinkage z_max > 0 (Δ > 0).

    Returns
    -------
    p_u, k_u : float
        Virgin pressure at z_max [Pa] and the line's slope [Pa/m]: p = p_u − k_u (z_max − Δ),
        with k_u from :func:`unloading_slope` (never above the virgin curve, passive). The
        line reaches p = 0 at the plastic sinkage z_max − p_u/k_u (the rut).
    """
    p_u = virgin_pressure(row, k, z_max)
    return p_u, unloading_slope(row, p_u, z_max)


@njit(cache=True, inline="always")
def reloading_pressure(row, k, z_max, delta):
    """Static pressure on Wong's unloading–reloading line (:func:`unloading_line`) at a
    sinkage Δ below the largest z_max [Pa] (≥ 0), and its slope dp/dΔ [Pa/m] (k_u where the
    pressure is positive, 0 below the rut)."""
    p_u, k_u = unloading_line(row, k, z_max)
    p = max(p_u - k_u * (z_max - delta), 0.0)
    return p, (k_u if p > 0.0 else 0.0)


@njit(cache=True, inline="always")
def repetitive_stresses(row, width_b, delta, delta_dot, j_long, j_lat, v_long, v_lat, z_max):
    """Wong's unloading/reloading law on the Bekker virgin curve, with viscous term."""
    if delta <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    k = row[F_K_C] / width_b + row[F_K_PHI]
    if delta >= z_max:
        p_static = virgin_pressure(row, k, delta)
        z_keep = delta
    else:
        p_static = reloading_pressure(row, k, z_max, delta)[0]
        z_keep = z_max
    p = p_static + row[F_DAMPING] * delta_dot
    if p <= 0.0:
        return 0.0, 0.0, 0.0, z_keep
    tau_long, tau_lat = janosi_shear(row, p, j_long, j_lat)
    return p, tau_long, tau_lat, z_keep


@njit(cache=True, inline="always")
def firm_stresses(row, width_b, delta, delta_dot, j_long, j_lat, v_long, v_lat, z_max):
    """Penalty contact with regularised isotropic Coulomb friction (hard road)."""
    if delta <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    p = row[F_FIRM_STIFFNESS] * delta + row[F_FIRM_DAMPING] * delta_dot
    z_keep = max(z_max, delta)
    if p <= 0.0:
        return 0.0, 0.0, 0.0, z_keep
    v_t = math.sqrt(v_long * v_long + v_lat * v_lat)
    if v_t == 0.0:
        return p, 0.0, 0.0, z_keep
    # tanh(v/ε)/v stays finite as v → 0: friction is a stiff viscous law below v_ε.
    scale = row[F_FIRM_MU] * p * math.tanh(v_t / row[F_FIRM_V_EPS]) / v_t
    return p, -scale * v_long, -scale * v_lat, z_keep


@njit(cache=True, inline="always")
def point_stresses(row, width_b, delta, delta_dot, j_long, j_lat, v_long, v_lat, z_max):
    """Dispatch to the point law named by the row's law code.

    Parameters
    ----------
    row : float64[N_SOIL_FIELDS]
        Soil kernel row (``SoilParameters.kernel_row``).
    width_b : float
        Bekker width b [m] (the track width).
    delta, delta_dot : float
        Sinkage along the link normal [m] (> 0 below the surface) and its rate [m/s].
    j_long, j_lat : float
        Shear displacements along u'2, u'1 [m], integrated up to now.
    v_long, v_lat : float
        Slip velocities along u'2, u'1 [m/s].
    z_max : float
        Largest sinkage of the current contact, from the state [m].

    Returns
    -------
    p, tau_long, tau_lat, z_max_new : float
        Pressure [Pa] (≥ 0, along +u'3), shear stresses on the link along +u'2, +u'1 [Pa],
        and the z_max to store [m] (0 once the point is above the surface).
    """
    code = int(row[F_LAW])
    if code == LAW_REPETITIVE:
        return repetitive_stresses(row, width_b, delta, delta_dot, j_long, j_lat,
                                   v_long, v_lat, z_max)
    if code == LAW_FIRM:
        return firm_stresses(row, width_b, delta, delta_dot, j_long, j_lat,
                             v_long, v_lat, z_max)
    return bekker_stresses(row, width_b, delta, delta_dot, j_long, j_lat,
                           v_long, v_lat, z_max)


@njit(cache=True)
def point_stresses_array(row, width_b, delta, delta_dot, j_long, j_lat, v_long, v_lat, z_max,
                         p, tau_long, tau_lat, z_max_new):
    """Vectorised :func:`point_stresses` over 1-D arrays of equal length (outputs in place)."""
    for i in range(delta.shape[0]):
        p[i], tau_long[i], tau_lat[i], z_max_new[i] = point_stresses(
            row, width_b, delta[i], delta_dot[i], j_long[i], j_lat[i],
            v_long[i], v_lat[i], z_max[i])


class Stresses(NamedTuple):
    """Stresses at contact points (arrays of the inputs' broadcast shape).

    Attributes
    ----------
    pressure : numpy.ndarray
        Normal pressure [Pa], ≥ 0.
    tau_long, tau_lat : numpy.ndarray
        Shear stress on the link along +u'2 and +u'1 [Pa].
    z_max : numpy.ndarray
        Largest sinkage to keep in the state [m].
    """

    pressure: np.ndarray
    tau_long: np.ndarray
    tau_lat: np.ndarray
    z_max: np.ndarray


class SoilLaw(Protocol):
    """A soil law at the numpy level: stresses at many contact points at once."""

    name: str

    def stresses(self, soil: SoilParameters, width_b: float, sinkage: np.ndarray,
                 sinkage_rate: np.ndarray, j_long: np.ndarray, j_lat: np.ndarray,
                 v_long: np.ndarray | float = 0.0, v_lat: np.ndarray | float = 0.0,
                 z_max: np.ndarray | float = 0.0) -> Stresses:
        """Stresses at points (units and conventions as in :func:`point_stresses`)."""
        ...


@dataclass(frozen=True)
class CompiledLaw:
    """A built-in law, evaluated by the same compiled point law as the link force.

    Parameters
    ----------
    name : str
        ``'bekker'``, ``'repetitive'`` or ``'firm'``.
    """

    name: str

    def stresses(self, soil: SoilParameters, width_b: float, sinkage: np.ndarray,
                 sinkage_rate: np.ndarray, j_long: np.ndarray, j_lat: np.ndarray,
                 v_long: np.ndarray | float = 0.0, v_lat: np.ndarray | float = 0.0,
                 z_max: np.ndarray | float = 0.0) -> Stresses:
        """Stresses at points; arguments broadcast together.

        Parameters
        ----------
        soil : SoilParameters
            Must use this law.
        width_b : float
            Bekker width b [m].
        sinkage, sinkage_rate : array_like
            Δ [m] (> 0 below the surface) and Δ̇ [m/s].
        j_long, j_lat : array_like
            Shear displacements along u'2, u'1 [m].
        v_long, v_lat : array_like
            Slip velocities along u'2, u'1 [m/s] (used by the firm law).
        z_max : array_like
            Largest sinkage reached in the contact [m] (used by the repetitive law).
        """
        if soil.law != self.name:
            raise ParameterError(f"soil '{soil.name}'", "law",
                                 f"is '{soil.law}', this law is '{self.name}'")
        if not (width_b > 0.0 and math.isfinite(width_b)):
            raise ParameterError(f"soil '{soil.name}'", "width_b", f"must be > 0, got {width_b}")
        arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (
            sinkage, sinkage_rate, j_long, j_lat, v_long, v_lat, z_max)))
        shape = arrays[0].shape
        flat = [np.array(a, dtype=float).ravel() for a in arrays]
        for label, a in zip(("sinkage", "sinkage_rate", "j_long", "j_lat", "v_long", "v_lat",
                             "z_max"), flat, strict=True):
            if not np.all(np.isfinite(a)):
                raise ParameterError(f"soil '{soil.name}'", label, "contains NaN or inf")
        out = [np.empty(flat[0].size) for _ in range(4)]
        point_stresses_array(soil.kernel_row(), float(width_b), *flat, *out)
        return Stresses(*(o.reshape(shape) for o in out))


BUILTIN_LAWS: dict[str, CompiledLaw] = {
    name: CompiledLaw(name) for name in ("bekker", "repetitive", "firm")
}


def law_for(soil: SoilParameters) -> SoilLaw:
    """The law object of ``soil`` (its ``law`` field)."""
    return BUILTIN_LAWS[soil.law]
