"""Every terrain kind's height and normal against its closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.tracked_vehicle import terrain as T
from fmus.tracked_vehicle.errors import ParameterError


def unit_normal(dzdx, dzdy):
    n = np.stack(np.broadcast_arrays(-np.asarray(dzdx, float), -np.asarray(dzdy, float),
                                     np.ones_like(np.asarray(dzdx, float))), axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def finite_difference_normal(terrain, x, y, h=1e-7):
    zx = (terrain.height(x + h, y) - terrain.height(x - h, y)) / (2 * h)
    zy = (terrain.height(x, y + h) - terrain.height(x, y - h)) / (2 * h)
    return unit_normal(zx, zy)


RNG = np.random.default_rng(11)
X = RNG.uniform(-5.0, 15.0, 400)
Y = RNG.uniform(-2.0, 2.0, 400)


def test_flat():
    t = T.flat(height=0.25)
    np.testing.assert_array_equal(t.height(X, Y), 0.25)
    np.testing.assert_array_equal(t.normal(X, Y), np.tile([0.0, 0.0, 1.0], (X.size, 1)))


def test_uniform_slope_in_degrees_and_percent():
    t = T.slope(angle_deg=30.0, lateral_grade_percent=10.0)
    g = math.tan(math.radians(30.0))
    np.testing.assert_allclose(t.height(X, Y), g * X + 0.1 * Y, atol=1e-12)
    np.testing.assert_allclose(t.normal(X, Y), unit_normal(np.full_like(X, g), 0.1), atol=1e-14)
    t60 = T.slope(grade_percent=60.0)
    assert t60.height(1.0, 0.0) == pytest.approx(0.6, abs=1e-15)
    # 60 % is 30.96 deg: the normal tilts back by that angle.
    assert math.degrees(math.acos(t60.normal(0.0, 0.0)[2])) == pytest.approx(30.9638, abs=1e-4)


def test_slope_from_level_ground_with_transition():
    g, x0, blend = 0.6, 10.0, 1.0
    t = T.slope(grade_percent=60.0, start=x0, transition=blend)
    x = np.linspace(0.0, 20.0, 2001)
    before, after = x < x0 - blend / 2, x > x0 + blend / 2
    inside = ~before & ~after
    z = t.height(x, 0.0)
    np.testing.assert_allclose(z[before], 0.0, atol=1e-14)
    np.testing.assert_allclose(z[after], g * (x[after] - x0), atol=1e-12)
    np.testing.assert_allclose(z[inside], g * (x[inside] - x0 + blend / 2) ** 2 / (2 * blend),
                               atol=1e-12)
    np.testing.assert_allclose(t.normal(x, 0.0), finite_difference_normal(t, x, 0.0), atol=2e-6)


def piecewise_linear(x, corners):
    xs, zs = zip(*corners, strict=True)
    return np.interp(x, xs, zs)


@pytest.mark.parametrize("ramp", [0.0, 0.3])
def test_ditch_piecewise_linear_away_from_fillets_and_c1_everywhere(ramp):
    start, length, depth, fillet = 6.0, 5.0, 0.2, 0.01
    t = T.ditch(start=start, length=length, depth=depth, ramp=ramp, fillet=fillet)
    r = max(ramp, 1e-3)
    corners = [(start, 0.0), (start + r, -depth), (start + length - r, -depth),
               (start + length, 0.0)]
    x = np.linspace(0.0, 15.0, 30001)
    fillets = [min(fillet, r)] * 4  # each corner's fillet, clipped to the ramp
    far = np.all([np.abs(x - c[0]) > f / 2 for c, f in zip(corners, fillets, strict=True)], axis=0)
    np.testing.assert_allclose(t.height(x[far], 0.3), piecewise_linear(x[far], corners),
                               atol=1e-12)
    # Wall slope: depth / ramp, the normal tilted accordingly on the ramps.
    mid = start + r / 2
    expected = unit_normal(-depth / r, 0.0)
    np.testing.assert_allclose(t.normal(mid, 0.0), expected, atol=1e-12)
    # C1: the normal equals the finite-difference one everywhere, fillets included (the step
    # h is small against the fillet's curvature radius f / |slope jump|: error <= h J / (4 f)).
    h = 1e-9
    np.testing.assert_allclose(t.normal(x, -0.7), finite_difference_normal(t, x, -0.7, h),
                               atol=max(1e-6, h * depth / r / fillets[0]))
    # Filleted corners never cut deeper than the ditch nor rise above the ground.
    z = t.height(x, 0.0)
    assert z.min() >= -depth - 1e-12 and z.max() <= 1e-12
    assert z[np.argmin(np.abs(x - (start + length / 2)))] == pytest.approx(-depth, abs=1e-12)


def test_step_up_and_down():
    up = T.step(position=1.0, height=0.3)
    assert up.height(0.99, 0.0) == 0.0 and up.height(1.02, 5.0) == pytest.approx(0.3, abs=1e-15)
    down = T.step(position=1.0, height=-0.15, ramp=0.1)
    x = np.array([1.02, 1.05, 1.08])
    np.testing.assert_allclose(down.height(x, 0.0), -1.5 * (x - 1.0), atol=1e-12)
    np.testing.assert_allclose(down.normal(x, 0.0), unit_normal(np.full(3, -1.5), 0.0),
                               atol=1e-12)


def test_half_round_bump_is_a_circle_with_foot_fillets():
    xc, r, rf = 2.0, 0.3, 0.01
    t = T.bump(position=xc, radius=r, fillet=rf)
    foot = math.sqrt((r + rf) ** 2 - rf**2)
    tangent = foot * r / (r + rf)
    x = np.linspace(xc - 0.5, xc + 0.5, 20001)
    s = np.abs(x - xc)
    circle, fil, ground = s < tangent, (s >= tangent) & (s < foot), s >= foot
    z = t.height(x, 1.0)
    np.testing.assert_allclose(z[circle], np.sqrt(r**2 - s[circle] ** 2), atol=1e-12)
    np.testing.assert_allclose(z[fil], rf - np.sqrt(rf**2 - (s[fil] - foot) ** 2), atol=1e-12)
    np.testing.assert_array_equal(z[ground], 0.0)
    # On the circle the normal is radial.
    radial = np.stack([x - xc, np.zeros_like(x), z], axis=-1) / r
    np.testing.assert_allclose(t.normal(x[circle], 0.0), radial[circle], atol=1e-12)
    np.testing.assert_allclose(t.normal(x, 0.0), finite_difference_normal(t, x, 0.0), atol=1e-5)
    seg = T.bump(position=0.0, radius=1.0, height=0.1, fillet=0.0)
    assert seg.height(0.0, 0.0) == pytest.approx(0.1, abs=1e-15)
    assert seg.height(math.sqrt(1 - 0.9**2) + 1e-9, 0.0) == 0.0


def test_washboard_whole_waves():
    a, lam = 0.025, 0.8
    t = T.washboard(amplitude=a, wavelength=lam, start=5.0, end=45.3)  # end -> 45.0
    x = np.linspace(0.0, 50.0, 5001)
    on = (x > 5.0) & (x < 45.0)
    expected = np.where(on, a * (1 - np.cos(2 * np.pi * (x - 5.0) / lam)), 0.0)
    np.testing.assert_allclose(t.height(x, 0.0), expected, atol=1e-12)
    slope = np.where(on, a * 2 * np.pi / lam * np.sin(2 * np.pi * (x - 5.0) / lam), 0.0)
    np.testing.assert_allclose(t.normal(x, 0.0), unit_normal(slope, 0.0), atol=1e-12)
    assert t.height(45.2, 0.0) == 0.0


def test_raster_bilinear_is_exact_for_a_plane_and_clamps_outside():
    a, b, c = 0.1, 0.05, -0.2
    xg = 1.0 + 0.5 * np.arange(7)
    yg = -1.0 + 0.25 * np.arange(9)
    grid = a + b * xg[:, None] + c * yg[None, :]
    t = T.raster(grid, x0=1.0, y0=-1.0, dx=0.5, dy=0.25)
    x = RNG.uniform(1.0, 4.0, 200)
    y = RNG.uniform(-1.0, 1.0, 200)
    np.testing.assert_allclose(t.height(x, y), a + b * x + c * y, atol=1e-13)
    np.testing.assert_allclose(t.normal(x, y), unit_normal(np.full_like(x, b), c), atol=1e-13)
    # Outside: the border value continues, with zero slope across the border.
    assert t.height(10.0, 0.0) == pytest.approx(a + b * 4.0, abs=1e-13)
    np.testing.assert_allclose(t.normal(10.0, 0.0), unit_normal(0.0, c), atol=1e-13)
    # A saddle cell: bilinear z = z00 (1-u)(1-v) + ... at a known interior point.
    saddle = T.raster(np.array([[0.0, 1.0], [1.0, 0.0]]), x0=0.0, y0=0.0, dx=2.0, dy=2.0)
    assert saddle.height(0.5, 1.0) == pytest.approx(0.75 * 0.5 + 0.25 * 0.5, abs=1e-15)


def test_tilt_adds_a_plane_to_any_kind():
    base = T.ditch(start=6.0, length=5.0, depth=0.2, ramp=0.3)
    t = T.tilted(base, grade_percent=5.0, lateral_grade_percent=-8.0)
    np.testing.assert_allclose(t.height(X, Y), base.height(X, Y) + 0.05 * X - 0.08 * Y,
                               atol=1e-12)


def test_soil_patches_last_match_wins():
    t = T.terrain_from_spec({"kind": "flat", "soil_patch": [
        {"soil": "heavy_clay_wes_40", "x_min": 0.0, "x_max": 10.0},
        {"soil": "dry_sand_lll", "x_min": 5.0, "x_max": 6.0, "y_min": 0.0, "y_max": 1.0},
    ]}, "test")
    assert t.soil_names == (None, "heavy_clay_wes_40", "dry_sand_lll")
    idx = t.soil_index(np.array([-1.0, 1.0, 5.5, 5.5, 11.0]), np.array([0.0, -3.0, 0.5, -0.5,
                                                                        0.0]))
    np.testing.assert_array_equal(idx, [0, 1, 2, 1, 0])


@pytest.mark.parametrize("build, field", [
    (lambda: T.ditch(start=0.0, length=5.0, depth=-0.2), "depth"),
    (lambda: T.ditch(start=0.0, length=5.0, depth=0.2, ramp=3.0), "ramp"),
    (lambda: T.ditch(start=0.0, length=float("nan"), depth=0.2), "length"),
    (lambda: T.step(position=1.0, height=0.0), "height"),
    (lambda: T.bump(position=0.0, radius=0.2, height=0.3), "height"),
    (lambda: T.bump(position=0.0, radius=0.2, fillet=0.0), "fillet"),
    (lambda: T.washboard(amplitude=0.02, wavelength=1.0, start=0.0, end=0.5), "end"),
    (lambda: T.slope(angle_deg=95.0), "grade_angle_deg"),
    (lambda: T.slope(grade_percent=10.0, angle_deg=5.0), "grade_percent"),
    (lambda: T.raster(np.ones((1, 5)), x0=0.0, y0=0.0, dx=1.0, dy=1.0), "grid"),
    (lambda: T.raster(np.ones((3, 3)), x0=0.0, y0=0.0, dx=0.0, dy=1.0), "dx"),
])
def test_non_physical_parameters_are_refused_naming_the_field(build, field):
    with pytest.raises(ParameterError) as err:
        build()
    assert err.value.field == field


def test_strings_are_not_silently_converted():
    with pytest.raises(ParameterError) as err:
        T.ditch(start=0.0, length="5", depth=0.2)
    assert err.value.field == "length"


@pytest.mark.parametrize("terrain", [
    T.flat(height=0.3),
    T.ditch(start=6.0, length=5.0, depth=0.2),
    T.ditch(start=6.0, length=5.0, depth=0.2, ramp=0.3),
    T.step(position=1.0, height=0.3),
    T.step(position=1.0, height=-0.15, ramp=0.1),
    T.profile([(0.0, 0.0), (1.0, 0.4), (2.0, 0.4), (2.2, 0.1), (3.0, 0.1)], slope_out=-0.5,
              fillet=0.5),
    T.bump(position=2.0, radius=0.3, fillet=0.01),
    T.washboard(amplitude=0.025, wavelength=0.8, start=5.0, end=45.0),
    T.raster(RNG.normal(0.0, 0.05, (40, 9)), x0=-5.0, y0=-2.0, dx=0.5, dy=0.5),
], ids=["flat", "ditch", "ditch-ramp", "step-up", "step-down", "profile", "bump", "washboard",
        "raster"])
def test_height_bound_is_above_every_height_and_reached(terrain):
    """Terrain.height_bound, the kernels' early-out for points above the ground: no height
    of the surface reaches it, and it is the highest height (within its margin and the
    sampling) where the surface has one."""
    x = np.linspace(-5.0, 50.0, 550001)
    z = np.concatenate([terrain.height(x, y) for y in np.linspace(-2.0, 2.0, 9)])
    bound = terrain.height_bound()
    assert np.all(z < bound)
    assert bound - z.max() < 1e-4


def test_height_bound_is_infinite_where_the_surface_climbs_without_end():
    assert T.tilted(T.flat(), grade_percent=5.0).height_bound() == math.inf
    assert T.profile([(0.0, 0.0), (1.0, 0.1)], slope_out=0.1).height_bound() == math.inf
    assert T.profile([(0.0, 0.0)], slope_in=-0.1).height_bound() == math.inf
