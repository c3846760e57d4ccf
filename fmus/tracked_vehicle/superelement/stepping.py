"""A communication step of the super-element vehicle in one compiled call.

:func:`step_held` does what the vehicle's Python did around the kernel, in the same order and
with the same functions, so the results are bit-identical: the ground memory's tile
reservation (:func:`.reservation.tiles_to_keep_free` against the pool's free tiles), the
internal steps (:func:`.kernel.advance`), the pool's overflow flag, the output ports
(:func:`.kernel.output_values`) and the rut outputs (:func:`.kernel.rut_outputs`). What
crosses into compiled code is one held reference (:mod:`..holder`), the inputs and four
scalars: each compiled call made from Python costs a few µs to dispatch (its arguments typed
and unboxed; ~5 µs for the rut outputs' tuple of field arrays), more than the rut outputs'
own work, and the step made five of them (measured, ``benchmarks/bench_superelement_kernel.py
model``).

Where the pool must grow first (a Python allocation, :meth:`..terrain.ground_memory.
GroundMemory.keep_free`), the call returns before stepping and says how many tiles it needs;
the vehicle grows the pool, holds the new field and calls again without the reservation
(nothing was stepped: the state is the one the need was computed from).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..holder import hold
from ..terrain.memory_kernel import C_OVERFLOW, C_TILES
from . import kernel as K
from .reservation import tiles_to_keep_free

#: :func:`step_held`'s status: the step is done (outputs written when asked)
DONE = 0
#: the pool needs free tiles first: ``value`` is the need (nothing was stepped)
GROW = 1
#: the state became non-finite after ``value`` internal steps
DIVERGED = 2
#: a write found the pool full (the flag is cleared, as ``GroundMemory.overflowed``)
OVERFLOWED = 3


class StepPack(NamedTuple):
    """What :func:`step_held` reads, held once per vehicle (and again when the ground
    memory's field is replaced: grown or restored).

    Attributes
    ----------
    x, diag, out : float64 arrays
        The vehicle's state, diagnostics and output vector (written in place).
    packed_floats, packed_ints : ndarray
        :func:`.kernel.pack_kernel` of the vehicle.
    field_fields : tuple
        ``tuple(GroundMemory.field)`` (an empty field without the ground memory).
    memory : bool
        The ground memory is on.
    boxes : float64[n_tracks, 4]
        The tracks' ground-point boxes of the reservation (zeros without the memory).
    reach, tile : float
        The reservation's reach at rest and tile side [m].
    margin : int
        Free tiles the pool keeps.
    pitch_radius : float
        Chain radius of the slip [m].
    hull_offset : float64[3]
        Hull mass centre from the lumped mass centre, chassis frame [m].
    track_y : float64[2]
        Lateral track centres, chassis frame [m].
    slip_floor : float
        Slip's track-speed floor [m/s].
    n_arms : int
        Arms of the vehicle.
    rear_x : float64[2]
        Per side, the rear hub's chassis x [m] (rut outputs).
    width, gap, band, width_share : float
        The rut outputs' track width, gap, band [m] and sampled share [-].
    depth_slots, profile_starts : int64[2]
        Slots of ``rut_depth_<side>`` and ``rut_profile_<side>_1``.
    n_stations : int
        Rut profile stations.
    """

    x: np.ndarray
    diag: np.ndarray
    out: np.ndarray
    packed_floats: np.ndarray
    packed_ints: np.ndarray
    field_fields: tuple
    memory: bool
    boxes: np.ndarray
    reach: float
    tile: float
    margin: int
    pitch_radius: float
    hull_offset: np.ndarray
    track_y: np.ndarray
    slip_floor: float
    n_arms: int
    rear_x: np.ndarray
    width: float
    gap: float
    band: float
    width_share: float
    depth_slots: np.ndarray
    profile_starts: np.ndarray
    n_stations: int


def hold_pack(pack: StepPack):
    """``pack`` behind one compiled reference (:func:`..holder.hold`), as a plain tuple (a
    NamedTuple field of a structure does not box back)."""
    return hold(tuple(pack))


@njit(cache=True)
def step_held(held, inputs, n_steps, h, relax, outputs, reserve):
    """One communication step: ``n_steps`` internal steps of ``h`` [s] at ``inputs``, with
    the settling damping ``relax`` [1/s], then (``outputs``) the output ports into ``out``;
    with ``reserve``, first the ground memory's tile reservation (the call after the pool
    grew skips it: it steps on whatever the pool holds, as the Python step did).

    Returns
    -------
    (int, int)
        Status (:data:`DONE`, :data:`GROW`, :data:`DIVERGED`, :data:`OVERFLOWED`) and its
        value: the tiles needed (:data:`GROW`) or the internal steps done
        (:data:`DIVERGED`); 0 otherwise.
    """
    (x, diag, out, pf, pi, field_fields, memory, boxes, reach, tile, margin, pitch_radius,
     hull_offset, track_y, slip_floor, n_arms, rear_x, width, gap, band, width_share,
     depth_slots, profile_starts, n_stations) = held.value
    count = field_fields[5]
    if memory and reserve:  # the reservation and GroundMemory.keep_free's test
        need = tiles_to_keep_free(x, boxes, n_steps * h, reach, tile)
        if field_fields[3].shape[0] - count[C_TILES] < max(need, margin):
            return GROW, need
    done = K.advance(x, n_steps, h, inputs, pf, pi, field_fields, memory, relax, diag)
    if done < n_steps:
        return DIVERGED, done
    if memory and count[C_OVERFLOW] != 0:  # GroundMemory.overflowed: read and clear
        count[C_OVERFLOW] = 0
        return OVERFLOWED, 0
    if outputs:
        K.output_values(x, diag, pitch_radius, hull_offset, track_y, slip_floor, out, n_arms)
        if memory:
            K.rut_outputs(x, field_fields, rear_x, track_y, width, gap, band, width_share,
                          out, depth_slots, profile_starts, n_stations)
        else:  # the paper's per-contact ground keeps no rut
            for side in range(2):
                out[depth_slots[side]] = 0.0
                start = profile_starts[side]
                for k in range(n_stations):
                    out[start + k] = 0.0
    return DONE, 0
