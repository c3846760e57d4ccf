"""Ground memory (issue 12): the sparse field and the point laws against it, closed forms."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from fmus.tracked_vehicle.errors import DataFileError, ParameterError
from fmus.tracked_vehicle.soil import load_soil, soil_names, soil_table
from fmus.tracked_vehicle.soil.laws import unloading_line
from fmus.tracked_vehicle.soil.link_force import (
    N_SOIL_STATE,
    link_soil_wrench,
    link_soil_wrench_memory,
    sub_area_layout,
)
from fmus.tracked_vehicle.soil.memory_law import memory_pressure
from fmus.tracked_vehicle.soil.rigs import RigLink
from fmus.tracked_vehicle.terrain import flat
from fmus.tracked_vehicle.terrain.ground_memory import (
    RUT_BAND,
    RUT_GAP,
    RUT_WIDTH_SHARE,
    TILE_BYTES,
    GroundMemory,
    MemorySettings,
    default_settings,
    rut_depth_behind,
)
from fmus.tracked_vehicle.terrain.memory_kernel import (
    RUT_ACROSS_SAMPLES,
    RUT_BACK_SAMPLES,
    TILE,
    missing_tiles_near,
    write_many,
)

LINK = RigLink.default()
B = LINK.width


class MemoryLink:
    """One flat link (4 x 1 sub-areas) over flat ground with a ground memory."""

    def __init__(self, soil, memory=None, per_contact=False):
        self.soil = soil
        self.terrain = flat()
        self.table = soil_table([soil])
        self.offsets, self.area = sub_area_layout(LINK.length, LINK.width, 4, 1)
        self.half = np.array([0.5 * LINK.length / 4, 0.5 * LINK.width])
        self.memory = memory or GroundMemory()
        self.per_contact = per_contact
        self.pos = np.zeros((1, 3))
        self.rot = np.eye(3)[None].copy()
        self.vel = np.zeros((1, 3))
        self.omega = np.zeros((1, 3))
        self.state = np.zeros((1, 4, N_SOIL_STATE))
        self.force = np.zeros((1, 3))
        self.moment = np.zeros((1, 3))
        self.pressure = np.zeros((1, 4))
        self.sinkage = np.zeros((1, 4))

    def at(self, z, x=0.0, y=0.0, dt=1e-3):
        """Place the link face at depth z [m] (no sinkage rate) and evaluate; mean pressure."""
        self.pos[0] = (x, y, -z)
        kind, params, grid, meta = self.terrain.kernel_args()
        args = (self.pos, self.rot, self.vel, self.omega, self.offsets, self.area)
        tail = (B, self.table, self.terrain.patches, kind, params, grid, meta, dt)
        if self.per_contact:
            link_soil_wrench(*args, *tail, self.state, self.force, self.moment,
                             self.pressure, self.sinkage)
        else:
            self.memory.ensure_margin()
            link_soil_wrench_memory(*args, self.half, *tail, self.memory.field, self.state,
                                    self.force, self.moment, self.pressure, self.sinkage)
        return float(self.pressure.mean())


def _wong(soil, z_u):
    k = soil.modulus(B)
    p_u = k * z_u**soil.n
    k_u = max(soil.unload_k0 + soil.unload_A_u * z_u, max(1.0, soil.n) * p_u / z_u)
    return k, p_u, k_u


@pytest.mark.parametrize("name", ["lete_sand", "dry_sand_lll"])
def test_plate_load_unload_reload_follows_wongs_law(name):
    """Load to z1, unload, reload, load beyond z1: virgin curve, Wong's line, rut = plastic
    depth, virgin again beyond z1 (relative 1e-6: same formula, float32 memory)."""
    soil = load_soil(name)
    link = MemoryLink(soil)
    z1 = 0.06
    k, p_u, k_u = _wong(soil, z1)
    for z in np.linspace(0.005, z1, 12):  # virgin loading
        assert link.at(z) == pytest.approx(k * z**soil.n, rel=1e-9)
    rut = z1 - p_u / k_u
    assert 0.0 < rut < z1
    for z in np.linspace(z1, rut + 1e-4, 7):  # unloading along the line
        assert link.at(z) == pytest.approx(max(p_u - k_u * (z1 - z), 0.0), rel=1e-5, abs=1.0)
    assert link.at(0.5 * rut) == 0.0  # above the deformed surface: no contact
    mem = link.memory.read(np.array([0.0]), np.array([0.0]))[0]
    assert mem[0] == pytest.approx(rut, rel=1e-6)
    assert mem[1] == pytest.approx(z1, rel=1e-6)
    for z in np.linspace(rut + 1e-3, z1, 5):  # reloading on the same line
        assert link.at(z) == pytest.approx(p_u - k_u * (z1 - z), rel=1e-5)
    z2 = 1.3 * z1  # beyond: the virgin curve again, and a deeper rut
    assert link.at(z2) == pytest.approx(k * z2**soil.n, rel=1e-6)
    _, p2, k2 = _wong(soil, z2)
    link.at(0.0)
    assert link.memory.read(np.array([0.0]), np.array([0.0]))[0, 0] == pytest.approx(
        z2 - p2 / k2, rel=1e-6)


def test_rigid_plate_leaves_a_rut_of_its_footprint_only():
    """The rut covers the link's 0.152 x 0.381 m face and nothing outside it."""
    soil = load_soil("dry_sand_lll")
    link = MemoryLink(soil)
    link.at(0.05)
    link.at(-0.1)
    _, p_u, k_u = _wong(soil, 0.05)
    h = link.memory.cell
    xs = np.arange(-0.3, 0.3, h) + 0.5 * h
    ys = np.arange(-0.3, 0.3, h) + 0.5 * h
    xx, yy = np.meshgrid(xs, ys, indexing="ij")
    rut = link.memory.read(xx.ravel(), yy.ravel())[:, 0].reshape(xx.shape)
    inside = (np.abs(xx) < 0.5 * LINK.width) & (np.abs(yy) < 0.5 * LINK.length)
    assert np.allclose(rut[inside], 0.05 - p_u / k_u, rtol=1e-6)
    assert np.all(rut[~inside] == 0.0)


def test_parked_link_under_steady_load_does_not_creep():
    """A link held at a depth below its largest one: the same pressure every step."""
    link = MemoryLink(load_soil("dry_sand_lll"))
    link.at(0.05)
    ps = [link.at(0.049) for _ in range(50)]
    assert max(ps) == min(ps) > 0.0


def _slide(link, z, v, steps, dt=1e-3, x=0.0):
    link.vel[0] = (0.0, v, 0.0)
    taus = []
    for _ in range(steps):
        link.at(z, x=x, y=link.pos[0, 1], dt=dt)
        taus.append(link.force[0, 1])
    link.vel[0] = 0.0
    return taus


def test_shear_carries_on_where_the_soil_was_sheared_and_starts_at_zero_on_fresh_soil():
    """Slide a loaded link, lift it out, put it down again: with the soil memory the shear
    force resumes where it was; the paper's per-contact reset restarts it from zero; on fresh
    soil (moved sideways by 1 m) it starts from zero in both."""
    soil = load_soil("lete_sand")
    for per_contact in (False, True):
        link = MemoryLink(soil, per_contact=per_contact)
        z = 0.04
        link.at(z)
        first = _slide(link, z, -0.05, 100)  # the link slides rearwards: 5 mm
        link.at(-0.1)  # lifted out of the soil
        again = _slide(link, z, -0.05, 1)
        link.at(-0.1)
        fresh = _slide(link, z, -0.05, 1, x=1.0)
        assert abs(first[-1]) > 10 * abs(first[0])
        if per_contact:
            assert again[0] == pytest.approx(first[0], rel=0.05)
        else:  # resumed: one more 50 µm of slip on top of the 5 mm
            assert again[0] == pytest.approx(first[-1], rel=0.05)
        assert fresh[0] == pytest.approx(first[0], rel=0.05)


def test_a_link_lifted_between_two_grips_keeps_the_slip_it_made_off_the_soil():
    """Wong's j = i·x along the whole contact (NTVPM): 5 mm of slip loaded, 5 mm lifted off
    the soil, grip again: the shear force of 10 mm of slip (Janosi, K = 12 mm: 0.57 of the
    limit), as for a link that slid all 10 mm in contact, not of the soil's 5 mm (0.34)."""
    soil = load_soil("lete_sand")
    z = 0.04
    lifted = MemoryLink(soil)
    lifted.at(z)
    first = _slide(lifted, z, -0.05, 100)
    _slide(lifted, -0.1, -0.05, 100)  # off the soil, still slipping
    again = _slide(lifted, z, -0.05, 1)
    held = MemoryLink(soil)
    held.at(z)
    through = _slide(held, z, -0.05, 201)
    assert again[0] == pytest.approx(through[-1], rel=0.02)
    assert abs(again[0]) > 1.3 * abs(first[-1])


def test_field_grows_by_tiles_and_stays_within_budget():
    tiles = 4
    settings = MemorySettings(cell=0.025, max_bytes=tiles * TILE_BYTES, initial_tiles=1,
                              margin=1)
    mem = GroundMemory(settings)
    side = TILE * 0.025
    pts = np.array([[0.5 * side, 0.5 * side], [1.5 * side, 0.5 * side]])
    ones = np.ones((2, 2))
    mem.write(pts, np.array([[1.0, 0.0]] * 2), 0.001 * ones, np.array([[0.01, 0.02, 0.0, 0.0]] * 2))
    assert mem.n_tiles == 2
    far = np.array([[10 * side, 0.5 * side], [20 * side, 0.5 * side], [30 * side, 0.0]])
    with pytest.raises(ParameterError, match="max_memory_MiB"):
        mem.write(far, np.array([[1.0, 0.0]] * 3), 0.001 * np.ones((3, 2)),
                  np.array([[0.01, 0.02, 0.0, 0.0]] * 3))


def test_reservation_counts_the_tiles_a_box_still_lacks():
    """ensure_room_near keeps free exactly the tiles not made yet near the points (or the
    margin, if more): a box over 3 × 2 tiles lacks 6 on fresh ground, 5 once one is made,
    and the pool then holds every write inside the box without overflowing."""
    settings = MemorySettings(cell=0.0125, max_bytes=64 * TILE_BYTES, initial_tiles=1,
                              margin=1)
    mem = GroundMemory(settings)
    side = TILE * 0.0125
    corners = np.array([[0.0, 0.0, 9.0], [0.2 * side, 0.2 * side, 9.0],
                        [2.8 * side, 1.8 * side, 9.0]])  # the first row is not in the group
    rows = (slice(1, 3),)
    grow = 0.1 * side
    assert missing_tiles_near(mem.field, corners, 1, 3, grow) == 6
    assert missing_tiles_near(mem.field, corners, 1, 1, grow) == 0
    mem.write(np.array([[0.5 * side, 0.5 * side]]), np.array([[1.0, 0.0]]),
              np.array([[0.001, 0.001]]), np.array([[0.01, 0.02, 0.0, 0.0]]))
    assert missing_tiles_near(mem.field, corners, 1, 3, grow) == 5
    assert mem.ensure_room_near(corners, rows, grow)
    assert mem.field.coords.shape[0] - mem.n_tiles >= 5
    assert not mem.ensure_room_near(corners, rows, grow)  # already room: the pool is kept
    gx, gy = np.meshgrid(np.linspace(0.15, 2.85, 12) * side, np.linspace(0.15, 1.85, 8) * side)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    n = pts.shape[0]
    write_many(mem.field, pts, np.tile([1.0, 0.0], (n, 1)), np.full((n, 2), 0.001),
               np.tile([0.01, 0.02, 0.0, 0.0], (n, 1)), True)
    assert mem.n_tiles == 6 and not mem.overflowed()


def _busy_memory():
    rng = np.random.default_rng(1)
    mem = GroundMemory()
    n = 300
    pts = rng.uniform(-5.0, 5.0, (n, 2))
    ang = rng.uniform(0, 2 * math.pi, n)
    mem.write(pts, np.column_stack([np.cos(ang), np.sin(ang)]), np.tile([0.02, 0.19], (n, 1)),
              np.column_stack([rng.uniform(0, 0.05, n), rng.uniform(0.05, 0.1, n),
                               rng.normal(0, 0.01, n), rng.normal(0, 0.01, n)]))
    return mem


def test_bytes_round_trip_is_exact_and_files_round_trip(tmp_path):
    mem = _busy_memory()
    data = mem.to_bytes()
    back = GroundMemory.from_bytes(data)
    assert back.to_bytes() == data
    probe = np.random.default_rng(2).uniform(-5.5, 5.5, (2, 2000))
    assert np.array_equal(back.read(*probe), mem.read(*probe))
    path = mem.save(tmp_path / "ground_state.npz")
    loaded = GroundMemory.load(path)
    assert loaded.to_bytes() == data
    loaded.clear_shear()
    assert np.all(loaded.read(*probe)[:, 2:] == 0.0)
    assert np.array_equal(loaded.read(*probe)[:, :2], mem.read(*probe)[:, :2])


def test_bad_ground_state_files_are_refused_by_name(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(DataFileError, match=r"bad\.npz"):
        GroundMemory.load(bad)
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(DataFileError, match="missing"):
        GroundMemory.load(tmp_path / "other.npz")
    path = _busy_memory().save(tmp_path / "big.npz")
    small = dataclasses.replace(default_settings(), max_bytes=2 * TILE_BYTES)
    with pytest.raises(DataFileError, match="budget"):
        GroundMemory.load(path, small)
    with pytest.raises(DataFileError, match="ground state"):
        GroundMemory.from_bytes(b"GRNDMEM1" + bytes(10))


def _rut_band_numpy(memory, rear, heading, width, gap, band, share):
    """The numpy form rut_depth_behind had before it was compiled (the reference)."""
    back = np.linspace(gap, gap + band, RUT_BACK_SAMPLES)
    across = np.linspace(-0.5, 0.5, RUT_ACROSS_SAMPLES) * share * width
    hx, hy = float(heading[0]), float(heading[1])
    bb, aa = np.meshgrid(back, across, indexing="ij")
    x = rear[0] - bb * hx - aa * hy
    y = rear[1] - bb * hy + aa * hx
    return float(memory.read(x.ravel(), y.ravel())[:, 0].mean())


def test_compiled_rut_band_is_the_numpy_mean_bit_for_bit():
    """rut_depth_behind (compiled, no arrays) gives the numpy expression's mean exactly, over
    a field of random ruts, at random rear points and headings (including untouched
    ground)."""
    rng = np.random.default_rng(12)
    memory = GroundMemory()
    n = 400
    points = rng.uniform(-1.5, 1.5, (n, 2))
    angle = rng.uniform(0.0, 2.0 * np.pi, n)
    frames = np.column_stack([np.cos(angle), np.sin(angle)])
    sizes = np.column_stack([rng.uniform(0.01, 0.2, n), rng.uniform(0.01, 0.2, n)])
    values = np.column_stack([rng.uniform(0.0, 0.1, n), rng.uniform(0.0, 0.2, n),
                              np.zeros(n), np.zeros(n)])
    memory.write(points, frames, sizes, values)
    assert memory.n_tiles > 4
    hits = 0
    for _ in range(300):
        rear = rng.uniform(-2.0, 2.0, 2)
        a = rng.uniform(0.0, 2.0 * np.pi)
        heading = np.array([math.cos(a), math.sin(a)])
        args = (rear, heading, 0.381, RUT_GAP, RUT_BAND, RUT_WIDTH_SHARE)
        expected = _rut_band_numpy(memory, *args)
        assert rut_depth_behind(memory, *args) == expected
        hits += expected > 0.0
    assert hits > 100  # most bands lie on written ground


def _load_unload_cycle(row, width_b, z_u, n_points=801):
    """Load virgin soil to ``z_u`` and unload it to p = 0 through the compiled memory law.

    Returns the pressures of both paths on the loading grid [Pa], the work put in and
    returned per unit area [J/m²] (trapezoids over the law's own pressures) and the rut the
    memory keeps [m].
    """
    z_load = z_u * np.linspace(0.0, 1.0, n_points) ** 2  # refined near 0, where p ~ z^n
    rut = depth_max = 0.0
    p_load = np.empty(n_points)
    for i, z in enumerate(z_load):
        p_load[i], depth_max, rut = memory_pressure(row, width_b, z, 0.0, rut, depth_max)
    # unloading: on the loading grid (to compare with the virgin curve) and on a grid that
    # ends at the rut, where the line reaches p = 0 (exact trapezoids on a straight line)
    p_back = np.array([memory_pressure(row, width_b, z, 0.0, rut, depth_max)[0]
                       for z in z_load])
    z_line = np.linspace(z_u, rut, 201)
    p_line = np.array([memory_pressure(row, width_b, z, 0.0, rut, depth_max)[0]
                       for z in z_line])
    w_in = float(np.trapezoid(p_load, z_load))
    w_out = float(-np.trapezoid(p_line, z_line))
    return p_load, p_back, w_in, w_out, rut


def _passive_cases():
    soils = [load_soil(n) for n in soil_names()]
    soils = [s for s in soils if s.law != "firm"]
    # the optional toe changes the virgin curve near 0: one n < 1 soil with it
    lete = load_soil("lete_sand")
    soils.append(dataclasses.replace(lete, name="lete_sand+toe", toe_stiffness=5.0e6))
    return soils


@pytest.mark.parametrize("soil", _passive_cases(), ids=lambda s: s.name)
def test_load_unload_cycle_is_passive_and_leaves_a_non_negative_rut(soil):
    """Over a load–unload cycle from virgin soil, at sinkages from 0.5 mm to 0.3 m (the
    M113's 3–4 mm on LETE sand among them), the soil returns at most the work put in, the
    unloading line never rises above the virgin curve (the virgin curve is the state
    boundary), and the rut is ≥ 0. Closed forms (pure Bekker curve, no toe): work in
    k z_u^(n+1)/(n+1); work returned by the line p_u − k_u (z_u − z) down to p = 0:
    p_u²/(2 k_u); rut z_u − p_u/k_u. Wong's fit k_u = k_0 + A_u z_u alone (without the
    floor k_u ≥ max(1, n) p_u/z_u) fails this on LETE sand below z_u ≈ 24 mm."""
    row = soil_table([soil])[0]
    k = soil.modulus(B)
    for z_u in np.geomspace(5e-4, 0.3, 9):
        p_load, p_unload, w_in, w_out, rut = _load_unload_cycle(row, B, z_u)
        p_u, k_u = unloading_line(row, k, z_u)
        assert rut >= 0.0
        assert rut == pytest.approx(max(z_u - p_u / k_u, 0.0), rel=1e-9, abs=1e-12)
        assert np.all(p_unload <= p_load * (1 + 1e-12) + 1e-9)  # below the virgin curve
        w_out_closed = p_u**2 / (2.0 * k_u) if p_u / k_u <= z_u else p_u * z_u / 2.0
        assert w_out == pytest.approx(w_out_closed, rel=2e-3)
        if soil.toe_stiffness == 0.0:
            assert w_in == pytest.approx(p_u * z_u / (soil.n + 1.0), rel=2e-3)
        assert w_out <= w_in * (1.0 + 1e-9), (soil.name, z_u, w_out / w_in)
        # the fit itself, where it is used, is passive; where it is not, the floor is active
        k_fit = soil.unload_k0 + soil.unload_A_u * z_u
        if k_fit < max(1.0, soil.n) * p_u / z_u:
            assert k_u > k_fit


def test_wongs_fit_alone_would_make_lete_sand_an_energy_source_at_the_m113_sinkage():
    """The physics error the floor prevents, in numbers: at z_u = 3.6 mm on LETE sand, Wong's
    fit alone (k_0 = 0) k_u = A_u z_u (1.8 MN/m³, a tenth of the secant p_u/z_u ≈ 18 MN/m³)
    would return p_u z_u − k_u z_u²/2 ≈ 1.7× the work of loading on its way back to the
    original surface. The floored law (the chord) returns (n + 1)/2 of it and keeps no rut."""
    soil = dataclasses.replace(load_soil("lete_sand"), unload_k0=0.0)
    k = soil.modulus(B)
    z_u = 3.6e-3
    p_u = k * z_u**soil.n
    k_fit = soil.unload_k0 + soil.unload_A_u * z_u
    w_in = p_u * z_u / (soil.n + 1.0)
    assert k_fit < 0.2 * p_u / z_u
    assert p_u * z_u - 0.5 * k_fit * z_u**2 > 1.5 * w_in  # what the unfloored fit gives back
    _, _, w_in_law, w_out_law, rut = _load_unload_cycle(soil_table([soil])[0], B, z_u)
    assert w_out_law / w_in_law == pytest.approx(0.5 * (soil.n + 1.0), rel=2e-3)
    assert rut == pytest.approx(0.0, abs=1e-12)


def test_lete_sand_keeps_its_sinkage_as_rut_at_the_m113_sinkage():
    """With the small-sinkage stiffness k_0 of the data file (4e8 Pa/m) Wong's line
    k_u = k_0 + A_u z_u lies below the virgin curve at every sinkage, the floor is not
    needed, and at 3.6 mm the sand springs back p_u/k_u ≈ 0.16 mm: 95 % of the sinkage
    stays as rut, and the cycle keeps all but p_u²/(2 k_u) of the work of loading."""
    soil = load_soil("lete_sand")
    k = soil.modulus(B)
    z_u = 3.6e-3
    p_u = k * z_u**soil.n
    k_u = soil.unload_k0 + soil.unload_A_u * z_u
    assert k_u > max(1.0, soil.n) * p_u / z_u
    _, _, w_in, w_out, rut = _load_unload_cycle(soil_table([soil])[0], B, z_u)
    assert rut == pytest.approx(z_u - p_u / k_u, rel=1e-9)
    assert p_u / k_u == pytest.approx(1.6e-4, rel=0.05)
    assert rut > 0.95 * z_u
    assert w_out == pytest.approx(p_u**2 / (2.0 * k_u), rel=2e-3)
    assert w_out < 0.1 * w_in
