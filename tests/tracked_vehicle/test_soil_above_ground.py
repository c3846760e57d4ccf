"""The soil kernel's shortcut for sub-areas above the ground (issue 14).

``link_force._above_ground`` replaces the ray of a sub-area whose point is at or above the
ground right below it: the ray must then find no sinkage (a crossing at s <= 0 or none), on
every terrain kind, at ditch walls and with tilted links. If the shortcut claimed a point
the ray puts below ground, the soil force would change: the check below fails then.
"""

from __future__ import annotations

import numpy as np

from fmus.tracked_vehicle import terrain as T
from fmus.tracked_vehicle.soil.link_force import _above_ground
from fmus.tracked_vehicle.terrain import kernel


def _terrains():
    return (T.flat(), T.ditch(start=6.0, length=5.0, depth=0.2),
            T.ditch(start=2.0, length=3.0, depth=0.3, ramp=0.4),
            T.step(position=3.0, height=0.15), T.bump(position=4.0, radius=0.4),
            T.iso8608("D", seed=4, length=20.0, width=3.0),
            T.tilted(T.flat(), grade_percent=30.0))


def _cases(rng: np.random.Generator, terrain: T.Terrain, n: int):
    x = rng.uniform(0.0, 14.0, n)
    x[: n // 2] = rng.choice([2.0, 3.0, 4.0, 5.0, 6.0, 11.0], n // 2) + rng.normal(0, 0.02, n // 2)
    y = rng.uniform(-1.4, 1.4, n)
    z = terrain.height(x, y) + rng.uniform(-0.25, 0.25, n)
    tilt = np.radians(rng.uniform(0.0, 78.0, n))  # link faces within FACING_MIN of vertical
    azimuth = rng.uniform(0.0, 2 * np.pi, n)
    u = np.column_stack([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth),
                         np.cos(tilt)])
    return np.column_stack([x, y, z]), u


def test_a_point_above_the_ground_gets_no_sinkage_from_the_ray():
    rng = np.random.default_rng(14)
    claimed = 0
    for terrain in _terrains():
        p, u = _cases(rng, terrain, 4000)
        args = terrain.kernel_args()
        out = np.empty((p.shape[0], 8))
        kernel.rays_many(p, u, *args, out)
        above = np.array([_above_ground(px, py, pz, *args) for px, py, pz in p])
        claimed += int(above.sum())
        assert np.all(out[above, 0] <= 0.0), terrain.description
        # and the shortcut is no stricter than needed: below the ground it never claims
        below = p[:, 2] < terrain.height(p[:, 0], p[:, 1]) - 1e-6
        assert not np.any(above & below), terrain.description
    assert claimed > 5000  # the cases do test the shortcut
