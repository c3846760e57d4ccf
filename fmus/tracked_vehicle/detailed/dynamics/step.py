"""The detailed vehicle's communication step in one compiled call (issue 14).

:meth:`..model.DetailedVehicle.step_values` without user elements: the ground memory's room
check, the sub-steps (:func:`.system.advance`), the memory's overflow flag, the work totals
and every output (:func:`..outputs.step_outputs`), the same operations in the same order as
the separate calls (``_memory_ready``, ``_run``, ``_advance``, ``step_outputs``), from one
crossing into compiled code instead of four: in the chain each crossing costs ~2.5 times what
it costs alone (the model's memory traffic evicts the interpreter's working set).
"""

from __future__ import annotations

from numba import njit

from ...borrow import borrowed
from ...terrain.memory_kernel import C_OVERFLOW, C_TILES, missing_tiles_near
from ..outputs import step_outputs
from .system import DIAG_BRAKE_WORK, DIAG_WORK_IN, OK, advance

NEED_ROOM = -1
"""Returned before any sub-step when the ground memory needs more free tiles (the third value
is the count of missing tiles, for :meth:`GroundMemory.keep_free`)."""
OVERFLOW = -2
"""Returned after the sub-steps when a write found the memory's pool full (flag cleared)."""
NON_FINITE = -3
"""Returned after the outputs when one of them is not finite."""


@njit(cache=True)
def step_packed(s, held, n, h, soil_every, grow, margin, vz_start, dt, yaw0, work_total, out):
    """One communication step of ``n`` sub-steps of ``h`` [s] on the packed system ``s``
    (:func:`.system.pack_system`) and the held :class:`..outputs.StepOutputs`.

    ``grow`` [m] and ``margin`` (tiles) are the ground memory's room check
    (``_memory_ready``: every tile within ``grow`` of a track's links, and at least
    ``margin``, must be free); ``work_total`` [2] receives the step's input and brake work
    [J]; ``out`` the outputs. Returns ``(code, k, need)``: ``code`` is ``.system.OK``, a
    divergence status of :func:`.system.advance` (``k`` its sub-step), or :data:`NEED_ROOM`
    (``need`` tiles missing; nothing advanced), :data:`OVERFLOW` or :data:`NON_FINITE`.
    """
    p = held.value
    if p.rut_on:
        field = borrowed(s.g.field)  # no reference counts per tile (..borrow)
        r = borrowed(s.r)
        links = p.links
        need = 0
        for side in range(links.shape[0]):
            need += missing_tiles_near(field, r, links[side, 0], links[side, 1], grow)
        # GroundMemory.keep_free(need): room when capacity - tiles >= max(need, margin)
        if field.coords.shape[0] - field.count[C_TILES] < max(need, margin):
            return NEED_ROOM, 0, need
    st, k = advance(n, h, s.r, s.q, s.v, s.w, s.mass, s.inertia, s.fixed, s.m, s.g, s.wk,
                    s.inputs, s.rs_extra, s.ts_extra, s.brake_z, 0.0, soil_every)
    if st != OK:
        return st, k, 0
    if p.rut_on:  # GroundMemory.overflowed(): read and clear the flag
        count = s.g.field.count
        hit = count[C_OVERFLOW] != 0
        count[C_OVERFLOW] = 0
        if hit:
            return OVERFLOW, n, 0
    work_total[0] += s.wk.diag[DIAG_WORK_IN]
    work_total[1] += s.wk.diag[DIAG_BRAKE_WORK]
    if not step_outputs(s, held, vz_start, dt, yaw0, out):
        return NON_FINITE, n, 0
    return OK, n, 0
