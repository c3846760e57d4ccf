"""Per-link ground forces inside the sub-step loop: gather link poses, call the soil kernel
(:func:`..soil.link_force.link_soil_wrench`, which holds every soil law including the firm
ground penalty contact), scatter the wrenches back onto the link bodies.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ...soil.link_force import link_soil_wrench, link_soil_wrench_memory
from ...terrain.ground_memory import GroundMemory

#: ``GroundModel.memory``: the paper's ground (Eq. 11 on the original surface, shear restarted
#: at every contact) or the ground with memory (:mod:`...soil.memory_law`)
PER_CONTACT = 0
SOIL_MEMORY = 1


class GroundModel(NamedTuple):
    """Terrain, soil and the soil state of every link sub-area.

    ``links`` are the link body rows (both tracks); ``state`` [L, S, N_SOIL_STATE] is part
    of the vehicle state; the other arrays are scratch. ``acc_force`` [L, 3] and
    ``acc_pressure`` [L, S] receive the means over one :func:`.system.advance` call.
    ``field`` is the ground memory's arrays (used when ``memory`` is ``SOIL_MEMORY``; its
    pool is replaced when it grows), ``sub_half`` the half length and
    half width of a sub-area's footprint [m].
    """

    links: np.ndarray
    sub_offsets: np.ndarray
    sub_area: float
    width_b: float
    soil_table: np.ndarray
    patches: np.ndarray
    kind: int
    params: np.ndarray
    grid: np.ndarray
    grid_meta: np.ndarray
    state: np.ndarray
    pos: np.ndarray
    rot: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    force: np.ndarray
    moment: np.ndarray
    pressure: np.ndarray
    sinkage: np.ndarray
    acc_force: np.ndarray
    acc_pressure: np.ndarray
    memory: int
    field: tuple
    sub_half: np.ndarray


def make_ground(links: np.ndarray, sub_offsets: np.ndarray, sub_area: float, width_b: float,
                soil_table: np.ndarray, terrain, n_state: int,
                memory: GroundMemory | None = None,
                sub_half: tuple[float, float] = (0.0, 0.0)) -> GroundModel:
    """Allocate a :class:`GroundModel` for the link rows ``links`` on ``terrain``.

    Parameters
    ----------
    links : int array [L]
        Body rows of all track links.
    sub_offsets : float [S, 3]
        Sub-area centres on the link ground face, link frame [m].
    sub_area : float
        Area of one sub-area [m²].
    width_b : float
        Bekker width (track width) [m].
    soil_table : float [nsoil, N_SOIL_FIELDS]
        Soil kernel rows, indexed by the terrain's patch soil index.
    terrain : Terrain
        The ground surface.
    n_state : int
        Soil state entries per sub-area.
    memory : GroundMemory or None
        The ground memory; None = the paper's per-contact ground.
    sub_half : (float, float)
        Half length and half width of a sub-area's footprint [m] (ground memory writes).
    """
    n = int(links.shape[0])
    s = int(sub_offsets.shape[0])
    kind, params, grid, grid_meta = terrain.kernel_args()
    return GroundModel(
        links=np.ascontiguousarray(links, dtype=np.int64),
        sub_offsets=np.ascontiguousarray(sub_offsets, dtype=np.float64),
        sub_area=float(sub_area), width_b=float(width_b),
        soil_table=np.ascontiguousarray(soil_table, dtype=np.float64),
        patches=np.ascontiguousarray(terrain.patches, dtype=np.float64),
        kind=int(kind), params=np.ascontiguousarray(params, dtype=np.float64),
        grid=np.ascontiguousarray(grid, dtype=np.float64),
        grid_meta=np.ascontiguousarray(grid_meta, dtype=np.float64),
        state=np.zeros((n, s, n_state)),
        pos=np.zeros((n, 3)), rot=np.zeros((n, 3, 3)), vel=np.zeros((n, 3)),
        omega=np.zeros((n, 3)), force=np.zeros((n, 3)), moment=np.zeros((n, 3)),
        pressure=np.zeros((n, s)), sinkage=np.zeros((n, s)),
        acc_force=np.zeros((n, 3)), acc_pressure=np.zeros((n, s)),
        memory=PER_CONTACT if memory is None else SOIL_MEMORY,
        field=(memory or GroundMemory()).field,
        sub_half=np.array(sub_half, dtype=np.float64),
    )


@njit(cache=True, inline="always")
def hold_ground_forces(g, force, torque):
    """Add the soil wrench of the last evaluation again (multirate: the soil is sampled
    every few internal steps, see :func:`.system.advance`)."""
    for i in range(g.links.shape[0]):
        b = g.links[i]
        for a in range(3):
            force[b, a] += g.force[i, a]
            torque[b, a] += g.moment[i, a]
            g.acc_force[i, a] += g.force[i, a]
        for s in range(g.pressure.shape[1]):
            g.acc_pressure[i, s] += g.pressure[i, s]


@njit(cache=True, inline="always")
def ground_forces(g, h, r, v, rot, ww, force, torque):
    """Add the soil wrench of every link (force at its origin + moment), world axes.

    ``h`` is the time the wrench is held for (the soil's shear-displacement increment).
    """
    n = g.links.shape[0]
    if n == 0:
        return
    for i in range(n):
        b = g.links[i]
        for a in range(3):
            g.pos[i, a] = r[b, a]
            g.vel[i, a] = v[b, a]
            g.omega[i, a] = ww[b, a]
            for c in range(3):
                g.rot[i, a, c] = rot[b, a, c]
    if g.memory == SOIL_MEMORY:
        link_soil_wrench_memory(g.pos, g.rot, g.vel, g.omega, g.sub_offsets, g.sub_area,
                                g.sub_half, g.width_b, g.soil_table, g.patches, g.kind,
                                g.params, g.grid, g.grid_meta, h, g.field, g.state, g.force,
                                g.moment, g.pressure, g.sinkage)
    else:
        link_soil_wrench(g.pos, g.rot, g.vel, g.omega, g.sub_offsets, g.sub_area, g.width_b,
                         g.soil_table, g.patches, g.kind, g.params, g.grid, g.grid_meta, h,
                         g.state, g.force, g.moment, g.pressure, g.sinkage)
    hold_ground_forces(g, force, torque)
