"""Sinkage along the link normal (paper Eq. 6-8) against a brute-force geometric solution.

The brute force samples f(s) = Z(p + s u) - (p_z + s u_z) densely on the search range, takes
the sign change nearest to s = 0 on the side of the surface, and bisects it to 1e-13 m. It
shares only the height function Z with the solver under test (heights are checked against
closed forms in test_terrain_surfaces.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from fmus.tracked_vehicle import terrain as T
from fmus.tracked_vehicle.terrain import kernel

SAMPLES = 40001  # 50 µm spacing over ±1 m


def brute_force(terrain: T.Terrain, p: np.ndarray, u: np.ndarray) -> float:
    u = u / np.linalg.norm(u)
    s = np.linspace(-kernel.SEARCH_RANGE, kernel.SEARCH_RANGE, SAMPLES)

    def f(s):
        q = p + np.multiply.outer(s, u)
        return terrain.height(q[..., 0], q[..., 1]) - q[..., 2]

    f0 = f(np.array(0.0))
    values = f(s)
    if f0 > 0:  # below ground: first crossing going up along u
        idx = np.nonzero((s[:-1] >= 0) & (np.sign(values[:-1]) != np.sign(values[1:])))[0]
        if idx.size == 0:
            return kernel.NO_CONTACT
        k = idx[0]
    else:  # above ground: first crossing going down
        idx = np.nonzero((s[1:] <= 0) & (np.sign(values[:-1]) != np.sign(values[1:])))[0]
        if idx.size == 0:
            return kernel.NO_CONTACT
        k = idx[-1]
    lo, hi = s[k], s[k + 1]
    flo = f(np.array(lo))
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        fm = f(np.array(mid))
        if np.sign(fm) == np.sign(flo):
            lo, flo = mid, fm
        else:
            hi = mid
        if hi - lo < 1e-13:
            break
    return 0.5 * (lo + hi)


def solve(terrain: T.Terrain, p: np.ndarray, u: np.ndarray) -> np.ndarray:
    out = np.empty((p.shape[0], 8))
    kernel.rays_many(p, u, *terrain.kernel_args(), out)
    return out


def tilted_axes(rng: np.random.Generator, n: int, max_tilt_deg: float) -> np.ndarray:
    tilt = np.radians(rng.uniform(0.0, max_tilt_deg, n))
    azimuth = rng.uniform(0.0, 2 * np.pi, n)
    return np.column_stack([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth),
                            np.cos(tilt)])


def check_against_brute_force(terrain, p, u, atol=2e-9):
    out = solve(terrain, p, u)
    for k in range(p.shape[0]):
        expected = brute_force(terrain, p[k], u[k])
        assert out[k, 0] == pytest.approx(expected, abs=atol), (k, p[k], u[k])
    return out


def test_flat_ground_is_one_newton_step_and_exact():
    terrain = T.flat(height=0.1)
    rng = np.random.default_rng(1)
    u = tilted_axes(rng, 50, 40.0)
    p = np.column_stack([rng.uniform(-5, 5, 50), rng.uniform(-2, 2, 50),
                         rng.uniform(-0.2, 0.4, 50)])
    out = solve(terrain, p, u)
    # Plane z = 0.1: the sinkage along u is (0.1 - p_z) / u_z exactly.
    np.testing.assert_allclose(out[:, 0], (0.1 - p[:, 2]) / u[:, 2], atol=1e-12)
    np.testing.assert_allclose(out[:, 3], 0.1, atol=1e-12)
    np.testing.assert_allclose(out[:, 4:7], np.tile([0.0, 0.0, 1.0], (50, 1)), atol=1e-15)
    assert out[:, 7].max() == 2  # initial evaluation + one Newton step


def test_steep_30_degree_slope_with_tilted_axis():
    terrain = T.slope(angle_deg=30.0, lateral_grade_percent=10.0)
    rng = np.random.default_rng(2)
    n = 40
    x = rng.uniform(-3, 3, n)
    y = rng.uniform(-1.5, 1.5, n)
    p = np.column_stack([x, y, terrain.height(x, y) + rng.uniform(-0.15, 0.15, n)])
    u = tilted_axes(rng, n, 35.0)
    out = check_against_brute_force(terrain, p, u)
    # On a plane the answer is closed form too: delta = (Z(p) - p_z) / (u·n / n_z).
    nrm = terrain.normal(x, y)
    exact = (terrain.height(x, y) - p[:, 2]) / (np.einsum("ij,ij->i", u, nrm) / nrm[:, 2])
    np.testing.assert_allclose(out[:, 0], exact, atol=1e-10)
    assert out[:, 7].max() <= 3


@pytest.mark.parametrize("ramp", [0.0, 0.05, 0.3])
def test_ditch_edges(ramp):
    terrain = T.ditch(start=5.0, length=5.0, depth=0.2, ramp=ramp)
    rng = np.random.default_rng(3)
    n = 60
    # Points around both edges, from above the lip down into the wall and the floor.
    edge = np.where(rng.random(n) < 0.5, 5.0, 10.0)
    x = edge + rng.uniform(-0.3, 0.3 + ramp, n) * np.where(edge == 5.0, 1, -1)
    y = rng.uniform(-1, 1, n)
    p = np.column_stack([x, y, rng.uniform(-0.3, 0.1, n)])
    u = tilted_axes(rng, n, 30.0)
    out = check_against_brute_force(terrain, p, u)
    hit = out[:, 0] > kernel.NO_CONTACT
    np.testing.assert_allclose(out[hit, 3], terrain.height(out[hit, 1], out[hit, 2]), atol=1e-9)
    assert out[:, 7].max() <= 25


def test_ditch_lip_with_pitched_link_converges_to_the_wall():
    # A link pitched 20° nose-down just past the lip of a vertical-wall ditch: its axis meets
    # the wall, not the floor. The crossing must lie on the wall (x within the 1 mm ramp).
    terrain = T.ditch(start=5.0, length=5.0, depth=0.2)
    a = math.radians(20.0)
    u = np.array([[math.sin(a), 0.0, math.cos(a)]])
    p = np.array([[4.99, 0.0, -0.1]])
    out = check_against_brute_force(terrain, p, u)
    assert 4.999 <= out[0, 1] <= 5.0011
    assert out[0, 0] > 0


def test_step_and_bump_and_washboard():
    rng = np.random.default_rng(4)
    n = 40
    for terrain, x_lo, x_hi in [
        (T.step(position=1.0, height=0.3), 0.7, 1.3),
        (T.step(position=1.0, height=-0.15, ramp=0.1), 0.8, 1.3),
        (T.bump(position=2.0, radius=0.3), 1.5, 2.5),
        (T.washboard(amplitude=0.03, wavelength=0.4, start=0.0, end=2.0), -0.2, 2.2),
    ]:
        x = rng.uniform(x_lo, x_hi, n)
        y = rng.uniform(-1, 1, n)
        p = np.column_stack([x, y, terrain.height(x, y) + rng.uniform(-0.1, 0.1, n)])
        u = tilted_axes(rng, n, 30.0)
        out = check_against_brute_force(terrain, p, u)
        assert out[:, 7].max() <= 25, terrain.description


def test_far_above_or_facing_away_is_not_in_contact():
    terrain = T.flat()
    p = np.array([[0.0, 0.0, 1.5], [0.0, 0.0, 0.1], [0.0, 0.0, -0.05]])
    u = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    assert np.all(terrain.sinkage_along(p, u) == T.NO_CONTACT)


def test_callable_from_other_compiled_code():
    @njit
    def total_sinkage(points, axes, kind, params, grid, grid_meta):
        total = 0.0
        for k in range(points.shape[0]):
            d, _, _, _, _, _, _ = T.ray_to_surface(points[k, 0], points[k, 1], points[k, 2],
                                                    axes[k, 0], axes[k, 1], axes[k, 2],
                                                    kind, params, grid, grid_meta)
            if d > 0.0:
                total += d
        return total

    terrain = T.slope(grade_percent=60.0)
    p = np.array([[1.0, 0.0, 0.5], [2.0, 0.0, 1.1]])
    u = np.tile([0.0, 0.0, 1.0], (2, 1))
    assert total_sinkage(p, u, *terrain.kernel_args()) == pytest.approx(0.1 + 0.1, abs=1e-12)


def test_iso8608_raster_and_tilted_raster():
    rng = np.random.default_rng(5)
    n = 60
    for terrain in (T.iso8608("E", seed=3, length=40.0, width=3.0),
                    T.tilted(T.iso8608("D", seed=4, length=40.0), grade_percent=30.0)):
        x = rng.uniform(1.0, 39.0, n)
        y = rng.uniform(-1.4, 1.4, n)
        p = np.column_stack([x, y, terrain.height(x, y) + rng.uniform(-0.1, 0.1, n)])
        u = tilted_axes(rng, n, 30.0)
        out = check_against_brute_force(terrain, p, u)
        # g lies on the surface and the normal there is the surface normal.
        np.testing.assert_allclose(out[:, 3], terrain.height(out[:, 1], out[:, 2]), atol=1e-9)
        np.testing.assert_allclose(out[:, 4:7], terrain.normal(out[:, 1], out[:, 2]), atol=1e-12)
        assert out[:, 7].max() <= 25


def test_near_tangent_ray_on_a_slope_and_the_evaluation_bound():
    # u tilted 59° into a 30° slope is almost parallel to it (f' = -0.02): the crossing is
    # far along the ray and Newton's step is capped; the march still reaches it exactly.
    terrain = T.slope(angle_deg=30.0)
    a = np.radians(np.array([59.0, 59.5, 60.5, 75.0]))
    u = np.column_stack([np.sin(a), np.zeros(4), np.cos(a)])
    p = np.array([[0.0, 0.0, -0.01], [0.0, 0.0, 0.004], [0.0, 0.0, 0.02], [0.0, 0.0, -0.05]])
    out = check_against_brute_force(terrain, p, u)
    limit = 1 + kernel.MAX_MARCH + kernel.MAX_REFINE
    assert out[:, 7].max() <= limit
    assert out[0, 0] == pytest.approx(0.01 / (np.cos(a[0]) - np.tan(np.pi / 6) * np.sin(a[0])),
                                      rel=1e-9)


def test_non_finite_pose_gives_nan_not_a_silent_no_contact():
    terrain = T.flat()
    p = np.array([[np.nan, 0.0, 0.0], [0.0, 0.0, 0.0]])
    u = np.array([[0.0, 0.0, 1.0], [0.0, np.inf, 1.0]])
    assert np.all(np.isnan(terrain.sinkage_along(p, u)))


def test_the_level_shortcut_is_the_ray_to_the_bit():
    """``kernel.ray_on_level`` (the soil kernel's ray on a level plane, without surface
    evaluations) answers only where its answer is the ray's, every bit of it: points above
    and below level ground, on ditch floors, near walls, fillets and ramp ends, with tilted
    links (some facing away). A wrong answer would change a sub-area's sinkage."""
    rng = np.random.default_rng(47)
    terrains = (T.flat(), T.ditch(start=6.0, length=5.0, depth=0.2),
                T.ditch(start=2.0, length=3.0, depth=0.3, ramp=0.4),
                T.step(position=3.0, height=0.15), T.bump(position=4.0, radius=0.4),
                T.tilted(T.flat(), grade_percent=30.0),
                T.iso8608("D", seed=4, length=20.0, width=3.0))
    answered = 0
    n = 3000
    for terrain in terrains:
        args = terrain.kernel_args()
        x = rng.uniform(0.0, 14.0, n)
        x[: n // 2] = (rng.choice([2.0, 3.0, 5.0, 6.0, 11.0], n // 2)
                       + rng.normal(0, 0.03, n // 2))
        y = rng.uniform(-1.4, 1.4, n)
        z = terrain.height(x, y) + rng.uniform(-0.15, 0.05, n)
        tilt = np.radians(rng.uniform(0.0, 95.0, n))
        azimuth = rng.uniform(0.0, 2 * np.pi, n)
        u = np.column_stack([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth),
                             np.cos(tilt)]) * rng.uniform(0.999, 1.001, (n, 1))
        for k in range(n):
            h, hx, hy = kernel.height_gradient(x[k], y[k], *args)
            got = kernel.ray_on_level(x[k], y[k], z[k], *u[k], h, hx, hy, args[0], args[1])
            if not got[0]:
                continue
            answered += 1
            ray = kernel.ray_to_surface(x[k], y[k], z[k], *u[k], *args)
            assert np.array(got[1:]).tobytes() == np.array(ray).tobytes(), \
                (terrain.description, k, got, ray)
    assert answered > 8000  # the cases do test the shortcut
