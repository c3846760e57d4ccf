"""Point soil laws and the compiled per-link soil force, against closed forms."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from fmus.tracked_vehicle.soil import load_soil, soil_names, soil_table
from fmus.tracked_vehicle.soil.laws import law_for
from fmus.tracked_vehicle.soil.link_force import (
    N_SOIL_STATE,
    S_IN_CONTACT,
    S_J_LAT,
    S_J_LONG,
    S_Z_MAX,
    link_soil_wrench,
    sub_area_layout,
)
from fmus.tracked_vehicle.soil.rigs import RigLink, static_sinkage
from fmus.tracked_vehicle.terrain import flat, slope

LINK = RigLink.default()  # the M113 T130 shoe of the vehicle data file
B = LINK.width


def rot_x(angle: float) -> np.ndarray:
    """Rotation about world X (pitch of a link whose u'2 points along +Y)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


class Links:
    """L links over a terrain with the compiled soil force; state kept between calls."""

    def __init__(self, soils, terrain=None, n_links=1, sub=(4, 1)):
        self.terrain = terrain or flat()
        self.table = soil_table(soils)
        self.offsets, self.area = sub_area_layout(LINK.length, LINK.width, *sub)
        s = self.offsets.shape[0]
        self.pos = np.zeros((n_links, 3))
        self.rot = np.repeat(np.eye(3)[None], n_links, axis=0)
        self.vel = np.zeros((n_links, 3))
        self.omega = np.zeros((n_links, 3))
        self.state = np.zeros((n_links, s, N_SOIL_STATE))
        self.force = np.zeros((n_links, 3))
        self.moment = np.zeros((n_links, 3))
        self.pressure = np.zeros((n_links, s))
        self.sinkage = np.zeros((n_links, s))

    def step(self, dt=1e-3):
        kind, params, grid, grid_meta = self.terrain.kernel_args()
        link_soil_wrench(self.pos, self.rot, self.vel, self.omega, self.offsets, self.area, B,
                         self.table, self.terrain.patches, kind, params, grid, grid_meta, dt,
                         self.state, self.force, self.moment, self.pressure, self.sinkage)
        return self.force[0].copy()


BEKKER_SOILS = [n for n in soil_names() if load_soil(n).law == "bekker"]


# Plate pressures [Pa] spanning a light link to a road wheel's peak (paper Fig. 7: ~400 kPa).
PLATE_PRESSURES = (5e3, 20e3, 50e3, 200e3, 400e3)
# Sinkages the plate test can resolve on the real terrain: above its 1e-10 m ray tolerance
# (with margin) and within its 1 m ray reach (with margin).
RESOLVABLE = (1e-8, 0.9)


def _closed_form_sinkage(soil, pressure):
    if soil.law == "firm":
        return pressure / soil.firm_stiffness
    return (pressure / soil.modulus(B)) ** (1.0 / soil.n)


@pytest.mark.parametrize("name", soil_names())
def test_uniformly_loaded_plate_sinks_as_bekker_closed_form(name):
    """z = (p / (k_c/b + k_phi))^(1/n) within 0.5 % (firm ground: z = p / k_f).

    Run through the compiled link force on the real terrain, at every plate pressure whose
    sinkage the terrain resolves; every soil has at least two such pressures.
    """
    soil = load_soil(name)
    checked = 0
    for pressure in PLATE_PRESSURES:
        expected = _closed_form_sinkage(soil, pressure)
        if not RESOLVABLE[0] <= expected <= RESOLVABLE[1]:
            continue
        z = static_sinkage(soil, pressure * LINK.area, LINK)
        assert z == pytest.approx(expected, rel=5e-3)
        assert abs(z / expected - 1.0) < 1e-8  # the log-space solve is far tighter
        checked += 1
    assert checked >= 2


@pytest.mark.parametrize("name", soil_names())
@pytest.mark.parametrize("pressure", PLATE_PRESSURES)
def test_point_law_inverts_exactly_at_every_pressure(name, pressure):
    """The compiled point law at the closed-form sinkage gives the plate pressure back, also
    where that sinkage (low-n clays: down to 1e-17 m) is far below what geometry resolves."""
    soil = load_soil(name)
    z = _closed_form_sinkage(soil, pressure)
    out = law_for(soil).stresses(soil, B, np.array([z]), 0.0, 0.0, 0.0)
    assert out.pressure[0] == pytest.approx(pressure, rel=1e-12)


def test_low_n_clay_sinkage_is_resolved_in_log_space():
    soil = load_soil("heavy_clay_wes_25")  # n = 0.13: z ~ 1e-7 m under 200 kPa
    z = static_sinkage(soil, 200e3 * LINK.area, LINK)
    assert 1e-8 < z < 1e-6
    assert z == pytest.approx((200e3 / soil.modulus(B)) ** (1 / soil.n), rel=1e-8)


def test_sinkage_below_the_terrain_resolution_is_refused_not_misreported():
    soil = load_soil("heavy_clay_wes_25")  # 10 kPa: closed form 1e-17 m
    with pytest.raises(ValueError, match="resolution"):
        static_sinkage(soil, 10e3 * LINK.area, LINK)


def test_pressure_per_sub_area_follows_its_own_sinkage_along_the_normal():
    """Pitched link on flat ground: Δ_s = −z_s / u'3_z per sub-area, p_s = k Δ_s^n."""
    soil = dataclasses.replace(load_soil("lete_sand"), damping=0.0)
    links = Links([soil])
    links.rot[0] = rot_x(math.radians(-4.0))  # nose (+y') down
    links.pos[0] = (0.0, 0.0, -0.02)
    links.step()
    u3 = links.rot[0][:, 2]
    z_points = links.pos[0, 2] + (links.offsets @ links.rot[0].T)[:, 2]
    delta = -z_points / u3[2]
    assert np.all(np.diff(delta) > 0)  # the front (+y') sub-areas dip deeper
    np.testing.assert_allclose(links.sinkage[0], delta, rtol=1e-12)
    np.testing.assert_allclose(links.pressure[0], soil.modulus(B) * delta**soil.n, rtol=1e-12)
    # force along u'3, moment about the origin = sum of r_s x F_s (the uneven pressure pitches)
    forces = links.area * links.pressure[0][:, None] * u3[None, :]
    levers = links.offsets @ links.rot[0].T
    np.testing.assert_allclose(links.force[0], forces.sum(axis=0), rtol=1e-12)
    np.testing.assert_allclose(links.moment[0], np.cross(levers, forces).sum(axis=0),
                               rtol=1e-10, atol=1e-9)
    assert links.moment[0, 0] > 0.0  # the deeper front pushes the nose up: moment about +X


def test_link_on_a_slope_sinks_along_its_own_normal():
    terrain = slope(angle_deg=15.0)
    soil = dataclasses.replace(load_soil("rubicon_sandy_loam"), damping=0.0)
    links = Links([soil], terrain=terrain)
    theta = math.radians(15.0)
    links.rot[0] = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(theta), -math.sin(theta)],
                             [0.0, math.sin(theta), math.cos(theta)]])
    # the slope rises along +X; align the link's u'2 with X instead
    links.rot[0] = np.array([[0.0, math.cos(theta), -math.sin(theta)], [1.0, 0.0, 0.0],
                             [0.0, math.sin(theta), math.cos(theta)]])
    n = links.rot[0][:, 2]
    depth = 0.03
    x0 = 2.0
    surface = np.array([x0, 0.0, terrain.height(np.array(x0), np.array(0.0)).item()])
    links.pos[0] = surface - depth * n
    links.step()
    np.testing.assert_allclose(links.sinkage[0], depth, rtol=1e-9)
    np.testing.assert_allclose(links.pressure[0], soil.modulus(B) * depth**soil.n, rtol=1e-9)


def test_top_run_link_gets_no_force_and_leaves_contact():
    links = Links([load_soil("rubicon_sandy_loam")], n_links=2)
    links.pos[:] = (0.0, 0.0, -0.02)
    links.vel[:, 1] = 0.1
    for _ in range(3):
        links.step()
    assert np.all(links.state[:, :, S_IN_CONTACT] == 1.0)
    links.rot[1] = rot_x(math.pi)  # upside down: u'3 points into the ground
    links.step()
    assert np.all(links.force[1] == 0.0) and np.all(links.moment[1] == 0.0)
    assert np.all(links.state[1] == 0.0) and np.all(links.pressure[1] == 0.0)
    assert links.force[0, 2] > 0.0


def test_viscous_term_and_rebound_rule():
    """p = k Δ^n + C Δ̇; on rebound p reaches 0 while the link is still below the surface."""
    soil = load_soil("rubicon_sandy_loam")
    assert soil.damping > 0.0
    links = Links([soil])
    delta = 0.03
    links.pos[0] = (0.0, 0.0, -delta)
    links.vel[0] = (0.0, 0.0, -0.2)  # sinking at 0.2 m/s
    links.step()
    k = soil.modulus(B)
    np.testing.assert_allclose(links.pressure[0], k * delta**soil.n + soil.damping * 0.2,
                               rtol=1e-12)
    rebound_speed = 1.01 * k * delta**soil.n / soil.damping  # faster than the soil recovers
    links.vel[0] = (0.0, 0.0, rebound_speed)
    links.step()
    assert np.all(links.pressure[0] == 0.0)
    np.testing.assert_allclose(links.sinkage[0], delta)  # still geometrically below
    assert np.all(links.state[0, :, S_IN_CONTACT] == 0.0)
    assert np.all(links.force[0] == 0.0)


@pytest.mark.parametrize("name", ["rubicon_sandy_loam", "lean_clay_wes_22", "snow_sweden"])
def test_shear_reaches_the_janosi_asymptote(name):
    """Dragged far past K, |τ|/p → c/p + tan φ, and τ follows (1 − e^(−j/K))."""
    soil = dataclasses.replace(load_soil(name), damping=0.0)
    links = Links([soil])
    delta = static_sinkage(soil, 5e3, LINK)
    links.pos[0] = (0.0, 0.0, -delta)
    speed, dt = 0.05, 1e-3
    links.vel[0] = (0.0, speed, 0.0)
    steps = 0
    while links.state[0, 0, S_J_LONG] < 0.5 * soil.K:
        links.step(dt)
        steps += 1
    j = links.state[0, 0, S_J_LONG]
    assert j == pytest.approx(steps * speed * dt)
    p = links.pressure[0, 0]
    tau_max = soil.cohesion + p * math.tan(soil.phi)
    assert -links.force[0, 1] == pytest.approx(
        LINK.area * tau_max * (1.0 - math.exp(-j / soil.K)), rel=1e-12)
    while links.state[0, 0, S_J_LONG] < 30 * soil.K:
        links.step(dt)
    ratio = -links.force[0, 1] / links.force[0, 2]
    assert ratio == pytest.approx(soil.cohesion / p + math.tan(soil.phi), rel=1e-9)
    assert links.force[0, 0] == pytest.approx(0.0, abs=1e-12)  # no lateral slip, no side force


def test_shear_displacement_restarts_at_a_new_contact():
    soil = load_soil("rubicon_sandy_loam")
    links = Links([soil])
    links.pos[0] = (0.0, 0.0, -0.02)
    links.vel[0] = (0.0, 0.1, 0.0)
    for _ in range(50):
        links.step(1e-3)
    np.testing.assert_allclose(links.state[0, :, S_J_LONG], 50 * 0.1e-3)
    links.pos[0, 2] = 0.01  # lifted out of the soil
    links.step(1e-3)
    assert np.all(links.state[0, :, S_J_LONG] == 0.0)
    assert np.all(links.force[0] == 0.0)
    links.pos[0, 2] = -0.02  # new contact: j starts from zero again
    links.step(1e-3)
    np.testing.assert_allclose(links.state[0, :, S_J_LONG], 0.1e-3)


def test_lateral_law_acts_across_the_link_with_its_own_modulus():
    soil = dataclasses.replace(load_soil("lete_sand"), damping=0.0, K_lateral=0.03)
    links = Links([soil])
    links.pos[0] = (0.0, 0.0, -0.01)
    links.vel[0] = (-0.1, 0.0, 0.0)  # side slip along -u'1
    for _ in range(100):
        links.step(1e-3)
    j_lat = links.state[0, 0, S_J_LAT]
    assert j_lat == pytest.approx(-0.01)
    p = links.pressure[0, 0]
    tau = (soil.cohesion + p * math.tan(soil.phi)) * (1.0 - math.exp(-abs(j_lat) / 0.03))
    assert links.force[0, 0] == pytest.approx(LINK.area * tau, rel=1e-12)  # resists: +X
    assert links.force[0, 1] == pytest.approx(0.0, abs=1e-12)
    assert np.all(links.state[0, :, S_J_LONG] == 0.0)


def test_shear_stress_follows_the_sign_of_the_shear_displacement():
    """Reversing the slip does not flip the stress at once: it falls through zero with j."""
    soil = load_soil("rubicon_sandy_loam")
    law = law_for(soil)
    j = np.array([0.02, 0.001, 0.0, -0.001, -0.02])
    out = law.stresses(soil, B, np.full(5, 0.02), np.zeros(5), j, np.zeros(5),
                       v_long=-0.1)  # slip velocity opposite to j for the first points
    assert np.all(np.sign(out.tau_long) == -np.sign(j))
    assert out.tau_long[2] == 0.0
    assert abs(out.tau_long[1]) < 0.2 * abs(out.tau_long[0])


def test_repetitive_law_unloads_on_wongs_line_and_rejoins_the_virgin_curve():
    soil = dataclasses.replace(load_soil("lete_sand"), law="repetitive", damping=0.0)
    law = law_for(soil)
    k = soil.modulus(B)
    z_u = 0.04
    z = np.linspace(0.02, 0.06, 41)
    out = law.stresses(soil, B, z, np.zeros_like(z), np.zeros_like(z), np.zeros_like(z),
                       z_max=z_u)
    virgin = k * z**soil.n
    p_u = k * z_u**soil.n
    k_u = soil.unload_k0 + soil.unload_A_u * z_u
    assert k_u > p_u / z_u  # Wong's line itself, not the floor, is active for this sand
    below = z < z_u
    np.testing.assert_allclose(out.pressure[below],
                               np.maximum(p_u - k_u * (z_u - z[below]), 0.0), rtol=1e-12)
    assert np.all(out.pressure[below] < virgin[below])
    np.testing.assert_allclose(out.pressure[~below], virgin[~below], rtol=1e-12)
    np.testing.assert_allclose(out.z_max, np.maximum(z, z_u))


def test_repetitive_law_floor_keeps_low_n_clay_below_the_virgin_curve():
    soil = dataclasses.replace(load_soil("heavy_clay_wes_40"), law="repetitive", damping=0.0)
    z_u = 1e-3
    z = np.linspace(1e-5, z_u, 50)
    out = law_for(soil).stresses(soil, B, z, np.zeros_like(z), np.zeros_like(z),
                                 np.zeros_like(z), z_max=z_u)
    assert np.all(out.pressure <= soil.modulus(B) * z**soil.n * (1 + 1e-12))


def test_firm_ground_penalty_and_regularised_coulomb_friction():
    soil = load_soil("asphalt")
    links = Links([soil])
    delta = 5e-4
    links.pos[0] = (0.0, 0.0, -delta)
    v = np.array([0.3, -0.4, 0.0])  # slip 0.5 m/s, 50 v_eps
    links.vel[0] = v
    links.step()
    p = soil.firm_stiffness * delta
    np.testing.assert_allclose(links.pressure[0], p, rtol=1e-12)
    friction = links.force[0, :2]
    expected = -soil.firm_mu * p * LINK.area * math.tanh(0.5 / soil.firm_v_eps) * v[:2] / 0.5
    np.testing.assert_allclose(friction, expected, rtol=1e-12)
    links.vel[0] = (0.0, 0.0, 1.0)  # pulling out fast: never pulls the link down
    links.step()
    assert np.all(links.force[0] == 0.0)


def test_soil_patches_select_the_soil_row_under_each_point():
    base, patch = load_soil("rubicon_sandy_loam"), load_soil("asphalt")
    terrain = flat().with_patches(np.array([[0.5, 10.0, -5.0, 5.0, 1.0]]), (None, "asphalt"))
    links = Links([base, patch], terrain=terrain, n_links=2)
    links.pos[0] = (0.0, 0.0, -1e-3)
    links.pos[1] = (1.0, 0.0, -1e-3)
    links.step()
    np.testing.assert_allclose(links.pressure[1], patch.firm_stiffness * 1e-3, rtol=1e-12)
    np.testing.assert_allclose(links.pressure[0], base.modulus(B) * 1e-3**base.n, rtol=1e-12)


def test_nan_pose_is_an_error_not_a_silent_zero():
    links = Links([load_soil("rubicon_sandy_loam")])
    links.pos[0] = (float("nan"), 0.0, -0.01)
    with pytest.raises(ValueError, match="NaN"):
        links.step()


def test_numpy_law_refuses_bad_input():
    soil = load_soil("rubicon_sandy_loam")
    with pytest.raises(ValueError, match="sinkage"):
        law_for(soil).stresses(soil, B, np.array([np.nan]), 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="law"):
        law_for(load_soil("asphalt")).stresses(soil, B, 0.01, 0.0, 0.0, 0.0)


def test_z_max_is_kept_below_ground_and_cleared_above():
    soil = dataclasses.replace(load_soil("lete_sand"), law="repetitive")
    links = Links([soil])
    links.pos[0, 2] = -0.03
    links.step()
    links.pos[0, 2] = -0.01
    links.step()
    np.testing.assert_allclose(links.state[0, :, S_Z_MAX], 0.03)
    links.pos[0, 2] = 0.001
    links.step()
    assert np.all(links.state[0, :, S_Z_MAX] == 0.0)


def test_linear_toe_bounds_the_stiffness_of_a_low_n_clay():
    """k_toe caps dp/dz at k_toe; above the toe sinkage the pure Bekker law is unchanged."""
    k_toe = 1.0e9
    soil = dataclasses.replace(load_soil("heavy_clay_wes_25"), damping=0.0,
                               toe_stiffness=k_toe)
    k = soil.modulus(B)
    z_toe = (k / k_toe) ** (1.0 / (1.0 - soil.n))
    z = np.geomspace(1e-9, 1e-1, 400)
    p = law_for(soil).stresses(soil, B, z, 0.0, 0.0, 0.0).pressure
    inside = z < z_toe
    np.testing.assert_allclose(p[inside], k_toe * z[inside], rtol=1e-12)
    np.testing.assert_allclose(p[~inside], k * z[~inside] ** soil.n, rtol=1e-12)
    slopes = np.diff(p) / np.diff(z)
    assert np.all(slopes <= k_toe * (1 + 1e-9))
    # the static sinkage under a track's 50 kPa is now resolvable: z = p / k_toe
    assert 50e3 / k_toe < z_toe
    assert static_sinkage(soil, 50e3 * LINK.area, LINK) == pytest.approx(50e3 / k_toe, rel=1e-8)


def test_toe_has_no_effect_for_n_above_one():
    soil = dataclasses.replace(load_soil("snow_us"), damping=0.0, toe_stiffness=1.0)
    z = np.geomspace(1e-6, 0.5, 50)
    p = law_for(soil).stresses(soil, B, z, 0.0, 0.0, 0.0).pressure
    np.testing.assert_allclose(p, soil.modulus(B) * z**soil.n, rtol=1e-12)


def test_soil_kernels_use_the_dependency_stamped_cache():
    """The compiled soil force is cached with a stamp over the sources it calls, so an edit of
    the terrain kernel or the laws recompiles it (numba checks only its own file)."""
    from fmus.tracked_vehicle.soil import _numba_cache

    locator = link_soil_wrench._cache._impl.locator
    assert type(locator).__name__ == "PackageStampedLocator"
    assert locator._stamped_sources == _numba_cache.KERNEL_SOURCES
    # same arguments, so the same once-per-process value (the files may be edited meanwhile)
    assert locator.get_source_stamp()[1] == _numba_cache.sources_stamp(
        _numba_cache.PACKAGE_DIR, _numba_cache.KERNEL_SOURCES)


def test_the_stamped_sources_are_all_the_package_code_the_kernels_import():
    """Every package module imported by a stamped source is itself stamped."""
    import ast

    from fmus.tracked_vehicle.soil._numba_cache import KERNEL_SOURCES, PACKAGE_DIR

    for name in KERNEL_SOURCES:
        path = PACKAGE_DIR / name
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level > 0:
                base = path.parent
                for _ in range(node.level - 1):
                    base = base.parent
                target = base.joinpath(*(node.module or "").split("."))
                rel = target.with_suffix(".py").relative_to(PACKAGE_DIR).as_posix()
                if rel in ("errors.py", "limits.py", "soil/_numba_cache.py"):
                    continue  # not compiled code (messages, bounds checked in Python)
                assert rel in KERNEL_SOURCES, f"{name} imports {rel}, not in KERNEL_SOURCES"


def test_sources_stamp_changes_with_a_source_file(tmp_path):
    from fmus.tracked_vehicle.soil._numba_cache import sources_stamp

    (tmp_path / "sub").mkdir()
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    before = sources_stamp(tmp_path, ("a.py", "sub/b.py"))
    sources_stamp.cache_clear()
    (tmp_path / "sub" / "b.py").write_text("y = 3\n")
    assert sources_stamp(tmp_path, ("a.py", "sub/b.py")) != before


def _slope_soils():
    """Every law branch a slope is taken on: Bekker (LETE sand), Bekker with its linear toe
    (a low-n clay), the repetitive law and the firm law."""
    lete = load_soil("lete_sand")
    clay = dataclasses.replace(load_soil("heavy_clay_wes_40"), toe_stiffness=1.0e9)
    return {"bekker": lete, "toe": clay, "repetitive": dataclasses.replace(lete,
            law="repetitive"), "firm": load_soil("asphalt")}


@pytest.mark.parametrize("name", ["bekker", "toe", "repetitive", "firm"])
def test_pressure_slope_is_the_laws_pressure_and_its_derivative(name):
    """``pressure_slope`` (the super-element's string solver's law) returns the pressure of
    ``point_stresses`` bit for bit, and (away from the laws' corners) the derivative of it
    along a path Δ̇(Δ) = Δ̇0 + r (Δ − Δ0) to a central difference's accuracy; with the
    memory (``memory_pressure_slope``) the pressure of ``memory_point_stresses``."""
    from fmus.tracked_vehicle.soil.laws import point_stresses, pressure_slope
    from fmus.tracked_vehicle.soil.memory_law import (
        memory_point_stresses,
        memory_pressure_slope,
    )

    row = _slope_soils()[name].kernel_row()
    b, r = 0.38, 40.0
    checked = 0
    for delta in np.geomspace(1.0e-5, 0.08, 23):
        for rate in (-0.05, 0.0, 0.02):
            for z_max in (0.0, 0.03):
                p, slope = pressure_slope(row, b, delta, rate, r, z_max)
                assert p == point_stresses(row, b, delta, rate, 0.0, 0.0, 0.0, 0.0, z_max)[0]
                for rut, depth_max in ((0.0, 0.0), (0.004, 0.03)):
                    pm, _ = memory_pressure_slope(row, b, delta, rate, r, rut, depth_max)
                    assert pm == max(memory_point_stresses(row, b, delta, rate, rut,
                                                           depth_max, 0.0, 0.0, 0.0, 0.0)[0],
                                     0.0)
                h = 1.0e-6 * delta
                lo = pressure_slope(row, b, delta - h, rate - r * h, r, z_max)[0]
                hi = pressure_slope(row, b, delta + h, rate + r * h, r, z_max)[0]
                if lo > 0.0 and abs(delta - z_max) > 2.0 * h:
                    assert slope == pytest.approx((hi - lo) / (2.0 * h), rel=1e-5)
                    checked += 1
    assert checked > 40


def test_janosi_shear_step_is_janosis_shear_at_both_displacements():
    """``janosi_shear_step`` (the super-element's finite difference of the shear): the shear
    at (j_long, j_lat) bit for bit, and at the stepped displacements to rounding of the
    stress (1e-15 of c + p tan φ), on both sides of 0, across it and at it."""
    from fmus.tracked_vehicle.soil.laws import janosi_shear, janosi_shear_step

    row = load_soil("lete_sand").kernel_row()
    p = 4.0e4
    tau_max = 1300.0 + p * math.tan(math.radians(31.1))
    for dj in (1.0e-9, 2.0e-7, 1.0e-5, 5.0e-3):
        for j in (-0.05, -1.0e-3, -1.5e-7, -dj, 0.0, 1.0e-8, 3.0e-4, 0.2):
            tl, tt, tl2, tt2 = janosi_shear_step(row, p, j, -0.7 * j, dj)
            assert (tl, tt) == janosi_shear(row, p, j, -0.7 * j)
            want = janosi_shear(row, p, j + dj, -0.7 * j + dj)
            assert tl2 == pytest.approx(want[0], rel=0.0, abs=1e-15 * tau_max)
            assert tt2 == pytest.approx(want[1], rel=0.0, abs=1e-15 * tau_max)
