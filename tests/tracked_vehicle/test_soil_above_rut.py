"""The ground-memory soil kernel's shortcut for sub-areas above their rut (issue 14).

``link_force._above_rut`` replaces the ray of a sub-area that is below the original surface
but not in contact: where it claims the point lies above the deformed surface, the ray and
the field read at its crossing must find the same (``delta <= rut_v / facing``, or no
sinkage at all), on every terrain kind, near ditch walls and fillets, across cell borders
and with tilted links. If it claimed a point the ray puts into the soil, a new contact would
be lost and the soil force would change: the check below fails then. ``level_over``, the
bound it rests on, is checked against the surface itself.
"""

from __future__ import annotations

import numpy as np

from fmus.tracked_vehicle import terrain as T
from fmus.tracked_vehicle.soil.link_force import FACING_MIN, _above_rut
from fmus.tracked_vehicle.terrain import kernel
from fmus.tracked_vehicle.terrain.ground_memory import GroundMemory
from fmus.tracked_vehicle.terrain.memory_kernel import M_INV_CELL, NO_TILE, read_cell


def _terrains():
    return (T.flat(), T.ditch(start=6.0, length=5.0, depth=0.2),
            T.ditch(start=2.0, length=3.0, depth=0.3, ramp=0.4),
            T.step(position=3.0, height=0.15), T.bump(position=4.0, radius=0.4),
            T.iso8608("D", seed=4, length=20.0, width=3.0),
            T.tilted(T.flat(), grade_percent=30.0))


def _rutted_field(rng: np.random.Generator) -> GroundMemory:
    """Ruts of 0-12 cm in every cell of a strip 0-14 m long, 0.4 m wide (one write a cell)."""
    mem = GroundMemory()
    h = mem.cell
    ix, iy = np.meshgrid(np.arange(int(14.0 / h)), np.arange(int(0.4 / h)), indexing="ij")
    pts = np.column_stack([(ix.ravel() + 0.5) * h, (iy.ravel() + 0.5) * h])
    n = pts.shape[0]
    rut = rng.uniform(0.0, 0.12, n)
    mem.write(pts, np.tile([1.0, 0.0], (n, 1)), np.full((n, 2), 1e-4),
              np.column_stack([rut, rut + 0.01, np.zeros(n), np.zeros(n)]))
    return mem


def _cases(rng: np.random.Generator, terrain: T.Terrain, n: int):
    x = rng.uniform(0.0, 14.0, n)
    walls = rng.choice([2.0, 3.0, 4.0, 5.0, 6.0, 11.0], n // 2)
    x[: n // 2] = walls + rng.normal(0, 0.02, n // 2)  # at walls, fillets and ramp ends
    y = rng.uniform(0.0, 0.4, n)
    z = terrain.height(x, y) - rng.uniform(0.0, 0.12, n)  # below the original surface
    tilt = np.radians(rng.uniform(0.0, 78.0, n))  # link faces within FACING_MIN of vertical
    tilt[: n // 4] = np.radians(rng.uniform(0.0, 3.0, n // 4))  # and nearly level ones
    azimuth = rng.uniform(0.0, 2 * np.pi, n)
    u = np.column_stack([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth),
                         np.cos(tilt)])
    return np.column_stack([x, y, z]), u


def test_a_point_claimed_above_its_rut_gets_no_contact_from_the_ray():
    rng = np.random.default_rng(14)
    mem = _rutted_field(rng)
    f = mem.field
    tile = np.array([NO_TILE, 0, -1], dtype=np.int64)
    claimed = 0
    for terrain in _terrains():
        p, u = _cases(rng, terrain, 4000)
        args = terrain.kernel_args()
        kind, params = args[0], args[1]
        out = np.empty((p.shape[0], 8))
        kernel.rays_many(p, u, *args, out)
        for k in range(p.shape[0]):
            z, _zx, _zy = kernel.height_gradient(p[k, 0], p[k, 1], *args)
            gap = z - p[k, 2]
            if not gap > kernel.TOLERANCE:
                continue  # the kernel's other shortcut (_above_ground)
            if not _above_rut(p[k, 0], p[k, 1], gap, u[k, 0], u[k, 1], u[k, 2], kind, params,
                              f.keys, f.slots, f.cells, f.meta[M_INV_CELL], tile):
                continue
            claimed += 1
            delta, gx, gy = out[k, 0], out[k, 1], out[k, 2]
            facing = u[k, 0] * out[k, 4] + u[k, 1] * out[k, 5] + u[k, 2] * out[k, 6]
            rut_v = read_cell(f, gx, gy)[0]
            # the kernel's no-contact outcome for a sub-area not in contact
            assert delta <= 0.0 or facing < FACING_MIN or delta <= rut_v * (1.0 / facing), \
                (terrain.description, k, delta, rut_v, facing)
    assert claimed > 2000  # the cases do test the shortcut


def test_level_over_is_one_plane_to_the_bit():
    rng = np.random.default_rng(15)
    spans = 0
    for terrain in _terrains():
        args = terrain.kernel_args()
        for x, half in zip(rng.uniform(-1.0, 15.0, 3000), rng.uniform(0.0, 0.05, 3000),
                           strict=True):
            if not kernel.level_over(x, half, args[0], args[1]):
                continue
            spans += 1
            xs = np.concatenate([[x - half, x + half], rng.uniform(x - half, x + half, 8)])
            zs = [kernel.height_gradient(xi, yi, *args)
                  for xi, yi in zip(xs, rng.uniform(-2.0, 2.0, xs.size), strict=True)]
            assert all(z == zs[0][0] and zx == 0.0 and zy == 0.0 for z, zx, zy in zs), \
                (terrain.description, x, half)
    assert spans > 4000
