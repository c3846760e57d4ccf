"""Super-element internals: belt envelope, lower-run layout, lumping, firm-ground friction and
the pitch mode the lower-run model was built to get right.

The vehicle API of both fidelities is tested in ``test_vehicle_fidelities.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.tracked_vehicle.assembly import assemble
from fmus.tracked_vehicle.soil.laws import point_stresses
from fmus.tracked_vehicle.soil.library import load_soil
from fmus.tracked_vehicle.soil.memory_law import memory_point_stresses
from fmus.tracked_vehicle.soil.parameters import F_FIRM_STIFFNESS, F_K_C, F_K_PHI, F_N, soil_table
from fmus.tracked_vehicle.superelement import kernel as K
from fmus.tracked_vehicle.superelement.model import _firm_ground_as_janosi
from fmus.tracked_vehicle.vehicle import VehicleOptions, create_vehicle


@pytest.fixture(scope="module")
def unsettled():
    return create_vehicle(VehicleOptions(fidelity="superelement", soil="asphalt", settle=False))


def design_circles(veh, side=0):
    wheel_ch = veh._model.arm_pivot + veh._model.arm_wheel
    cu, cv, rad = np.zeros(7), np.zeros(7), np.zeros(7)
    K._belt_circles(side, wheel_ch, veh._model, cu, cv, rad)
    return cu, cv, rad


def test_envelope_of_two_equal_circles_is_the_closed_form():
    """Two circles of radius r, centres d apart: 2 d + 2 π r; unit forces ±2 along the line."""
    cu, cv, rad = np.array([0.0, 1.5]), np.array([0.0, 0.0]), np.array([0.3, 0.3])
    fu, fv = np.zeros(2), np.zeros(2)
    length = K.belt_envelope(cu, cv, rad, fu, fv)
    assert length == pytest.approx(2 * 1.5 + 2 * math.pi * 0.3, rel=1e-12)
    assert np.allclose(fu, [2.0, -2.0], atol=1e-12) and np.allclose(fv, 0.0, atol=1e-12)


def test_ordered_envelope_matches_gift_wrapping(unsettled):
    """The direct path (circles in order, lifted wheels dropped) equals the general search on
    random wheel displacements, or declines and leaves it to the search."""
    cu, cv, rad = design_circles(unsettled)
    rng = np.random.default_rng(7)
    taken = 0
    for _ in range(500):
        u2, v2 = cu.copy(), cv.copy()
        u2[1:6] += rng.normal(0.0, 0.01, 5)
        v2[1:6] += rng.normal(0.0, 0.03, 5)  # wheels in jounce and rebound, some off the belt
        f1u, f1v, f2u, f2v = (np.zeros(7) for _ in range(4))
        direct = K._ordered_envelope(u2, v2, rad, f1u, f1v)
        search = K._gift_wrap_envelope(u2, v2, rad, f2u, f2v)
        assert K.belt_envelope(u2, v2, rad, np.zeros(7), np.zeros(7)) == pytest.approx(
            search, abs=1e-12)
        if direct < 0.0:
            continue
        taken += 1
        assert direct == pytest.approx(search, abs=1e-12)
        assert np.allclose(f1u, f2u, atol=1e-12) and np.allclose(f1v, f2v, atol=1e-12)
    assert taken > 450  # the direct path is the usual one


def test_lower_run_covers_the_contact_length(unsettled):
    """The run's points cover the track width from half a pitch ahead of the first wheel
    centre to half a pitch behind the last: one link a track pitch long under each wheel, and
    the free spans between those links; the end spans lie above level ground at the design
    attitude."""
    veh = unsettled
    m = veh._model
    chord = m.gp_via_belt
    pitch = veh.data.track.pitch
    for side in (0, 1):
        on_side = m.gp_side == side
        area = m.gp_area[chord & on_side].sum()
        assert area == pytest.approx(m.track_width * (veh._contact_length + pitch), rel=1e-12)
    pts = veh._ground_point_positions(np.zeros(K.N_ARMS))
    lowest = pts[chord, 2].min()
    assert np.allclose(pts[chord, 2], lowest, atol=1e-9)  # the run is level at design
    assert (pts[~chord, 2] > lowest + 0.015).all()  # spans and wraps clear of the ground


def test_each_wheel_presses_one_link_and_the_belt_between_is_a_string(unsettled):
    """Under each road wheel one point, rigid with the wheel (both carriers the wheel), a
    pitch long at its bottom; between two wheels the points lie on the free span between
    those links, carried by both wheels in the string's support shares, so the kernel gives
    them the string's compliance T L / (a (L - a)) (its carriers differ)."""
    veh = unsettled
    m = veh._model
    pitch = veh.data.track.pitch
    run = m.gp_via_belt
    pressed = run & (m.gp_carrier[:, 0] == m.gp_carrier[:, 1])
    assert sorted(m.gp_carrier[pressed, 0]) == list(range(K.N_ARMS))
    assert np.allclose(m.gp_area[pressed], m.track_width * pitch, rtol=1e-12)
    wheels = veh._ground_point_positions(np.zeros(K.N_ARMS))
    string = run & ~pressed
    assert string.sum() == 2 * (veh.data.n_wheels - 1) * veh.params.points_per_wheel_gap
    for k in np.flatnonzero(string):
        a0, a1 = m.gp_carrier[k]
        x0 = wheels[pressed & (m.gp_carrier[:, 0] == a0), 0][0]
        x1 = wheels[pressed & (m.gp_carrier[:, 0] == a1), 0][0]
        lam = m.gp_weight[k, 1]
        assert wheels[k, 0] == pytest.approx((1 - lam) * x0 + lam * x1, abs=1e-12)
        # strictly between the two pressed links
        assert min(x0, x1) + 0.5 * pitch < wheels[k, 0] < max(x0, x1) - 0.5 * pitch


def _top_run_on_wheels_length(d) -> float:
    """Length of one M113 top run carried by the road wheels [m]: the hanging run lies on
    stations 2-4 (it clears stations 1 and 5 by 1-4 cm), and a free span's links go half to
    each support, so from midway between the sprocket and station 2 to midway between
    station 4 and the idler."""
    x = d.road_wheels.centre_x[0]
    return 0.5 * (d.sprocket.centre_x + x[1]) - 0.5 * (x[3] + d.idler.centre_x)


def test_lumping_keeps_the_vehicle_mass_and_puts_the_ground_run_on_the_wheels(unsettled):
    """Lumped chassis + arms = vehicle mass; the links on the run (about contact length /
    pitch per side) and the top-run links lying on the wheel tops ride on the arms, not on
    the hull."""
    veh = unsettled
    total = veh._model.mass + veh._model.arm_mass.sum()
    assert total == pytest.approx(veh.vehicle_mass, rel=1e-12)
    d = veh.data
    arm_wheel = d.road_arms.mass + d.road_wheels.mass
    on_arms = veh._model.arm_mass.sum() - K.N_ARMS * arm_wheel
    run_length = veh._contact_length + _top_run_on_wheels_length(d)
    expected = 2 * run_length / d.track.pitch * d.track.link_mass
    assert on_arms == pytest.approx(expected, rel=0.1)


def test_top_run_on_the_wheel_tops_rides_on_those_arms(unsettled):
    """The assembled top run hangs at the design tension onto the M113's road-wheel tops
    (no support rollers) at stations 2-4, as in the detailed model settled on asphalt:
    those links go to stations 2-4, none to stations 1 and 5 (clear of them) nor to a
    roller; the count per side is the length between the span midpoints over the pitch,
    within one link."""
    veh = unsettled
    d = veh.data
    bodies, index, _ = assemble(d)
    arm, roller = veh._top_run_supports(d, bodies, index)
    assert (roller < 0).all()
    per_arm = np.bincount(arm[arm >= 0], minlength=K.N_ARMS).reshape(2, 5)
    assert (per_arm[:, [0, 4]] == 0).all() and (per_arm[:, 1:4] > 0).all()
    expected = _top_run_on_wheels_length(d) / d.track.pitch
    assert np.abs(per_arm.sum(axis=1) - expected).max() <= 1.0


def test_firm_ground_rows_keep_the_pressure_and_saturate_at_coulomb():
    """The rewritten asphalt row gives the firm law's penalty pressure and a friction that
    builds up over the pad shear to μ p."""
    firm = soil_table([load_soil("asphalt")])
    row = _firm_ground_as_janosi(firm, 2.0e-3)[0]
    delta, delta_dot = 5.0e-4, 0.01
    p_firm = point_stresses(firm[0], 0.381, delta, delta_dot, 0.0, 0.0, 0.0, 0.0, 0.0)[0]
    p, tau_small, _, _ = point_stresses(row, 0.381, delta, delta_dot, 1.0e-4, 0.0, 0.0, 0.0,
                                        0.0)
    assert p == pytest.approx(p_firm, rel=1e-12)
    mu = load_soil("asphalt").firm_mu
    assert -tau_small == pytest.approx(mu * p * (1 - math.exp(-0.05)), rel=1e-12)
    tau_big = point_stresses(row, 0.381, delta, delta_dot, 0.1, 0.0, 0.0, 0.0, 0.0)[1]
    assert -tau_big == pytest.approx(mu * p, rel=1e-9)


def _release_frequency(mode: str) -> tuple[float, float]:
    from cosim.paper.checks import _fit_mode, _kick

    veh = create_vehicle(VehicleOptions(fidelity="superelement", soil="asphalt"))
    brakes = {"brake_torque_left": 2.0e4, "brake_torque_right": 2.0e4}
    veh.step(0.1, brakes)
    _kick(veh, 0.3 if mode == "bounce" else 0.0, 0.15 if mode == "pitch" else 0.0)
    t, y = [], []
    for _ in range(800):
        out = veh.step(0.005, brakes)
        t.append(veh.time)
        y.append(out["z" if mode == "bounce" else "pitch"])
    return _fit_mode(np.array(t), np.array(y))


def test_pitch_mode_is_the_suspension_on_a_free_rolling_run():
    """Braked release test on asphalt. The detailed model gives 0.54 Hz, ζ 0.25; a patch
    turning with the hull, or shear tying the wheel centres to the ground, gave 0.95 Hz and
    ζ 0.6. Accept 0.45–0.65 Hz and ζ below 0.35."""
    f_n, zeta = _release_frequency("pitch")
    assert 0.45 < f_n < 0.65
    assert zeta < 0.35


def test_bounce_mode_against_the_suspension_data():
    """Bounce: suspension data predict 1.64 Hz for the hull alone; the super-element's sprung
    mass also carries the links off the ground (+20 %): 1.3–1.6 Hz, ζ 0.2–0.45."""
    f_n, zeta = _release_frequency("bounce")
    assert 1.3 < f_n < 1.6
    assert 0.2 < zeta < 0.45


def test_traction_reaches_the_hull_through_the_sprocket_span():
    """On sand the shear of the run balances the track drive: traction = (torque − J ψ̈) / R_p
    − internal resistance (ψ̈ from the sprocket speed over the window), within 0.5 %.

    The balance is the track drive's equation of motion, so it holds for the traction of every
    internal step averaged over the window: on LETE sand the traction ripples at 80–110 Hz
    (std 1.2 kN on 8.9 kN: its wheels behind the first ride the soil's stiff reloading line), and
    a mean of one sample per 0.02 s communication step aliases that ripple (its 100 Hz onto the
    mean): it read +2.9 %. Left out, and below 0.02 % (measured): the hull's pitch acceleration
    on the drive inertia (J ω̇_y / R_p) and the implicit slip damping's step term. A shear
    force that missed the track drive (an end span's, a wrap point's) would show beyond 0.5 %
    (44 N)."""
    veh = create_vehicle(VehicleOptions(fidelity="superelement", soil="lete_sand",
                                        initial_speed=2.0))
    torque = 2500.0
    inputs = {"sprocket_torque_left": torque, "sprocket_torque_right": torque,
              "drawbar_force": 17.0e3}  # near steady speed
    for _ in range(30):
        veh.step(0.1, inputs)
    h = veh.internal_step
    steps = round(1.0 / h)
    w0, trac, speeds = veh.outputs()["sprocket_speed_left"], [], []
    for _ in range(steps):  # one internal step per call: every step's traction is seen
        out = veh.step(h, inputs)
        trac.append(veh.diagnostics()["traction_left"])
        speeds.append(out["sprocket_speed_left"])
    psi_dd = (speeds[-1] - w0) / (steps * h)
    m = veh._model
    rp = m.pitch_radius
    v_t = float(np.mean(speeds)) * rp
    f_int = (m.resistance_at_rest + m.resistance_per_speed * abs(v_t)) * m.resistance_weight
    expected = (torque - m.drive_inertia[0] * psi_dd) / rp - f_int
    assert np.mean(trac) == pytest.approx(expected, rel=0.005)


def test_sprocket_pays_for_the_soil_resistance():
    """At a held speed on dry sand with no drawbar, the sprocket torque carries the internal
    resistance plus the soil's resistance: forces on the wheels and, through the sprocket
    span, the hull (they would cost no torque if they acted on the belt like shear). With the
    ground memory the sprocket span and the front wheel's wrap press the soil ahead of the
    run's entry as it lies (the wheel sinks 0.11 m on this sand), and the entry's Bekker
    compaction resistance b k (z^(n+1) - z_prev^(n+1))/(n+1) counts only the soil below what
    they pressed: it is a part of the soil resistance, the rest is the pressure on the span
    and the wrap. The total is that of the detailed model within 0.7-1.3x (measured 4.5 kN,
    1.5 kN of it at the entry, against the detailed model's 5.2 kN on this sand: README, the
    thrust bench; 7.2 kN, all at the entry, while the span and wrap took the wheel's own depth
    off theirs)."""
    from cosim.paper.checks import SpeedHold

    veh = create_vehicle(VehicleOptions(fidelity="superelement", soil="dry_sand_lll",
                                        initial_speed=2.0))
    hold = SpeedHold(2.0, 2.0e4, 1.2e4)
    out = veh.outputs()
    torques, r_c = [], []
    for k in range(300):
        torque = hold.torque(out["speed"])
        out = veh.step(0.01, {"sprocket_torque_left": torque, "sprocket_torque_right": torque})
        if k >= 200:
            torques.append(torque)
            r_c.append(veh.diagnostics()["compaction_resistance"])
    m = veh._model
    rp = m.pitch_radius
    v_t = out["sprocket_speed_left"] * rp
    f_int = 2 * (m.resistance_at_rest + m.resistance_per_speed * abs(v_t)) * m.resistance_weight
    soil = 2 * np.mean(torques) / rp - f_int
    assert np.mean(r_c) > 0.0
    assert soil > 1.5 * np.mean(r_c)  # the span and the wrap carry their share
    assert 0.7 < soil / 5.2e3 < 1.3


def test_surge_on_the_pads_is_damped():
    """Braked on asphalt, a surge kick rings at ~10 Hz (hull on the pads' shear stiffness).
    The pads' hysteresis (3 ms) gives ζ ~ 0.1: the 5–20 Hz envelope falls below 40 % from
    0.1 s to 0.5 s (ζ 0.02 without it: ~55 %)."""
    from scipy.signal import butter, filtfilt, hilbert

    veh = create_vehicle(VehicleOptions(fidelity="superelement", soil="asphalt"))
    brakes = {"brake_torque_left": 2.0e4, "brake_torque_right": 2.0e4}
    veh.step(0.1, brakes)
    veh.set_chassis_velocity(np.array([0.05, 0.0, 0.0]), np.zeros(3))
    x = np.array([veh.step(0.002, brakes)["x"] for _ in range(300)])
    b, a = butter(4, [5 / 250, 20 / 250], btype="band")
    envelope = np.abs(hilbert(filtfilt(b, a, x - x[0])))
    spectrum = np.abs(np.fft.rfft(filtfilt(b, a, x - x[0])))
    assert 7.0 < np.fft.rfftfreq(x.size, 0.002)[np.argmax(spectrum)] < 13.0
    assert envelope[250] / envelope[50] < 0.4


# --------------------------------------------------------------------------- walls (issue 15)
def test_chord_face_normal_is_perpendicular_and_faces_into_the_belt():
    """A front span rising forward at 25°: tangent forward along it, face normal up and back
    (out of the ground face into the belt), whichever end the chord is given from."""
    ex, ey = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    up = math.radians(25.0)
    a, b = (math.cos(up), 0.0, math.sin(up)), (0.0, 0.0, 0.0)
    for p, q in ((a, b), (b, a)):
        tx, ty, tz, ux, uy, uz, length = K.chord_frame(*p, *q, ex, ey)
        assert (tx, ty, tz) == pytest.approx((math.cos(up), 0.0, math.sin(up)), abs=1e-12)
        assert (ux, uy, uz) == pytest.approx((-math.sin(up), 0.0, math.cos(up)), abs=1e-12)
        assert length == pytest.approx(1.0)


@pytest.mark.parametrize("k_taut", [0.0, 1.0e7])
@pytest.mark.parametrize("k_string", [3.0e4, 3.0e5, 3.0e6])
def test_end_span_string_and_soil_share_the_penetration(k_string, k_taut):
    """The soil depth d under an end-span point balances the soil's pressure on the point's
    area against the string's deflection y = (δ − d) / facing: A p(d) = (k + k_taut y²) y,
    0 < d < δ; a stiffer string leaves more of the penetration to the soil, and so does the
    tension the deflection adds (the belt's path lengthens)."""
    row = load_soil("lete_sand").kernel_row()
    b, delta, area, facing = 0.381, 0.05, 0.03, 0.8
    d, rate = K.string_depth(False, row, b, delta, 0.0, 0.0, 0.0, area, k_string, k_taut,
                             facing)
    p = point_stresses(row, b, d, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)[0]
    y = (delta - d) / facing
    assert 0.0 < d < delta
    assert area * p == pytest.approx((k_string + k_taut * y * y) * y, rel=1e-9)
    assert rate == 0.0
    stiffer = K.string_depth(False, row, b, delta, 0.0, 0.0, 0.0, area, 10.0 * k_string,
                             k_taut, facing)[0]
    assert stiffer > d
    tauter = K.string_depth(False, row, b, delta, 0.0, 0.0, 0.0, area, k_string,
                            k_taut + 1.0e7, facing)[0]
    assert tauter > d


@pytest.mark.parametrize("depth_prev", [0.0, 0.04, 0.06])
def test_string_depth_is_the_root_bisection_finds(depth_prev):
    """False position finds the force balance's root to 2^-40 of the bracket, as 60
    bisections do, on the virgin curve, across the virgin-line corner and on the stiff
    reloading line (LETE sand with memory, rut 30 mm, sinking at 0.2 m/s)."""
    row = load_soil("lete_sand").kernel_row()
    b, delta, area, facing, k_string, rut, rate = 0.381, 0.05, 0.03, 0.9, 3.0e5, 0.03, 0.2

    def balance(d):
        share = (d - rut) / (delta - rut)
        p = memory_point_stresses(row, b, d, rate * share, rut, depth_prev, 0.0, 0.0, 0.0,
                                  0.0)[0]
        return area * p - k_string * (delta - d) / facing

    lo, hi = rut, delta
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if balance(mid) > 0.0 else (mid, hi)
    d, d_rate = K.string_depth(True, row, b, delta, rate, rut, depth_prev, area, k_string,
                               0.0, facing)
    assert d == pytest.approx(0.5 * (lo + hi), abs=4.0 * 2.0**-40 * (delta - rut))
    assert d_rate == pytest.approx(rate * (d - rut) / (delta - rut), rel=1e-12)


def test_end_wheel_wrap_points_face_the_wheel_centre(unsettled):
    """The points on the belt wrapped round an end wheel sit on the belt circle (radius: wheel
    centre to the ground face), between the wheel's bottom and the span's tangent point,
    each on a short chord tangent to it (so its face normal is the radius)."""
    m = unsettled._model
    wrap = (m.gp_carrier[:, 0] == m.gp_carrier[:, 1]) & ~m.gp_via_belt & m.gp_relief.astype(bool)
    # M113: the sprocket span leaves the front wheel 25° up its wrap (36 mm above its
    # bottom), the idler span the rear one 13° up (9 mm): below the 15 mm clearance
    assert wrap.sum() == 2 * unsettled.params.points_per_end_wheel_arc
    for k in np.flatnonzero(wrap):
        o0, o1 = m.gp_offset[k]
        mid, chord = 0.5 * (o0 + o1), o1 - o0
        drop = -m.gp_offset[0, 0, 2]  # the run's: wheel centre to the ground face
        assert np.hypot(mid[0], mid[2]) == pytest.approx(drop, rel=1e-12)
        assert abs(mid @ chord) < 1e-12
        assert mid[0] > 0.0  # ahead of the front wheel
        assert drop + mid[2] > unsettled.params.end_wheel_arc_clearance
        assert not m.gp_via_belt[k]


def test_wheel_rim_points_cover_every_rim_no_span_wraps(unsettled):
    """Rim points (``points_per_wheel_arc``) on the belt circle ahead of and behind every road
    wheel, except the outward sides of the first and last (the end spans' wraps), from the
    clearance up to ``wheel_arc_angle`` from the bottom, facing the wheel centre, and not
    relieved by the wheel's depth (they press the soil as it lies)."""
    m = unsettled._model
    prm = unsettled.params
    n_w = unsettled.data.n_wheels
    rim = ((m.gp_carrier[:, 0] == m.gp_carrier[:, 1]) & ~m.gp_via_belt
           & ~m.gp_relief.astype(bool))
    assert rim.sum() == 2 * (2 * n_w - 2) * prm.points_per_wheel_arc
    drop = -m.gp_offset[0, 0, 2]
    for s in range(2):
        arms = np.arange(n_w * s, n_w * (s + 1))
        x_wheel = (m.arm_pivot + m.arm_wheel)[arms, 0]
        front, rear = arms[np.argmax(x_wheel)], arms[np.argmin(x_wheel)]
        for a in arms:
            mids = np.array([0.5 * (o0 + o1) for o0, o1 in m.gp_offset[rim & (m.gp_carrier[:, 0]
                                                                              == a)]])
            ahead, behind = int((mids[:, 0] > 0).sum()), int((mids[:, 0] < 0).sum())
            assert ahead == (0 if a == front else prm.points_per_wheel_arc)
            assert behind == (0 if a == rear else prm.points_per_wheel_arc)
            assert np.allclose(np.hypot(mids[:, 0], mids[:, 2]), drop, rtol=1e-12)
            phi = np.arctan2(np.abs(mids[:, 0]), -mids[:, 2])
            assert np.all(drop * (1.0 - np.cos(phi)) > prm.end_wheel_arc_clearance)
            assert np.all(phi < prm.wheel_arc_angle)


def test_a_parameters_file_asking_for_too_many_ground_points_is_refused(tmp_path):
    """Every size a data file asks for is bounded before it is allocated: a lower-run point
    count above MAX_POINTS_PER_SPAN stops loading with the key named, before any layout."""
    from fmus.tracked_vehicle.errors import ParameterError
    from fmus.tracked_vehicle.superelement.model import (
        MAX_POINTS_PER_SPAN,
        SUPERELEMENT_DATA,
        load_superelement_parameters,
    )

    shipped = load_superelement_parameters().points_per_wheel_arc
    line = f"points_per_wheel_arc = {shipped}"
    text = SUPERELEMENT_DATA.read_text()
    assert line in text
    bad = tmp_path / "superelement.toml"
    bad.write_text(text.replace(line, "points_per_wheel_arc = 1000000000"))
    with pytest.raises(ParameterError,
                       match=rf"points_per_wheel_arc.*at most {MAX_POINTS_PER_SPAN}"):
        load_superelement_parameters(bad)


def _string_depth_false_position(remember, row, b, delta, delta_dot, rut, depth_prev, area,
                                 k_string, k_taut, facing):
    """The string solver before Newton's (false position with the Illinois modification, to
    2^-40 of the bracket), as it was in the kernel: the reference for its roots."""
    def balance(d):
        share = (d - base) / (delta - base)
        if remember:
            p = memory_point_stresses(row, b, d, delta_dot * share, rut, depth_prev, 0.0, 0.0,
                                      0.0, 0.0)[0]
        else:
            p = point_stresses(row, b, d, delta_dot * share, 0.0, 0.0, 0.0, 0.0, 0.0)[0]
        y = (delta - d) / facing
        return area * p - (k_string + k_taut * y * y) * y

    base = rut if remember else 0.0
    lo = max(rut, 0.0) if remember else 0.0
    hi = delta
    if hi <= lo or (k_string <= 0.0 and k_taut <= 0.0):
        return delta
    tol = (hi - lo) * 2.0**-40
    g_lo = balance(lo)
    if g_lo >= 0.0:
        return lo
    g_hi = balance(hi)
    if g_hi <= 0.0:
        return delta
    d, last = lo, 0
    for _ in range(40):
        d_prev = d
        d = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
        g = balance(d)
        if g > 0.0:
            hi, g_hi = d, g
            if last == 1:
                g_lo *= 0.5
            last = 1
        else:
            lo, g_lo = d, g
            if last == -1:
                g_hi *= 0.5
            last = -1
        if g == 0.0 or abs(d - d_prev) <= tol or hi - lo <= tol:
            break
    return d


@pytest.mark.parametrize("soil", ["lete_sand", "asphalt"])
@pytest.mark.parametrize("remember", [False, True])
def test_string_depth_finds_the_root_false_position_found(soil, remember):
    """Newton's string solver (``string_depth``) against the false position it replaced, on
    2000 random string points (depth 0.05-60 mm, rates of ±1 m/s, tensions and spans of the
    M113's belt, faces up to 70° from the surface, ruts and earlier depths with the memory):
    the same root to 2^-39 of the bracket (measured: within 2^-41 on these and on the
    strings of a straight run and of the paper's ditch, per contact and with the memory),
    the same rate in the same share, and the fast unloadings whose balance can have more than
    one root (solved by false position still) bit for bit."""
    row = load_soil(soil).kernel_row()
    rng = np.random.default_rng(18)
    b = 0.381
    worst = 0.0
    slow = 0
    for _ in range(2000):
        delta = 10.0 ** rng.uniform(-4.3, -1.2)
        delta_dot = rng.choice([1.0, 0.01]) * rng.uniform(-1.0, 1.0)
        rut = rng.uniform(-0.5, 0.9) * delta if remember else 0.0
        depth_prev = rut + rng.uniform(0.0, 2.0) * delta if remember else 0.0
        area = rng.uniform(0.02, 0.1)
        k_string = 10.0 ** rng.uniform(4.0, 6.5)
        k_taut = 10.0 ** rng.uniform(5.0, 7.5) * rng.choice([0.0, 1.0])
        facing = rng.uniform(0.35, 1.0)
        args = (remember, row, b, delta, delta_dot, rut, depth_prev, area, k_string, k_taut,
                facing)
        d, rate = K.string_depth(*args)
        d_old = _string_depth_false_position(*args)
        base = rut if remember else 0.0
        lo = max(rut, 0.0) if remember else 0.0
        assert lo <= d <= delta
        if delta > lo:
            worst = max(worst, abs(d - d_old) / (delta - lo))
            assert rate == delta_dot * (d - base) / (delta - base) or d == delta
        y = (delta - lo) / facing  # the string's balance at lo (no soil pressure there)
        g_lo = -(k_string + k_taut * y * y) * y
        k = row[F_FIRM_STIFFNESS] if soil == "asphalt" else row[F_K_C] / b + row[F_K_PHI]
        guess = lo + (-g_lo / (area * k)) ** (1.0 if soil == "asphalt" else 1.0 / row[F_N])
        if delta > lo and not K._string_rises(remember, row, delta, delta_dot, base, g_lo,
                                              guess, area, k_string, facing):
            assert d == d_old  # false position still, where the root may not be one
            slow += 1
    assert slow > 50
    assert worst <= 2.0**-39


def test_a_link_laid_on_a_rising_edge_lies_on_the_bank_with_the_belt_behind_down_to_the_run():
    """laid_link_lay on the far wall of a vertical-walled ditch (0.2 m deep): the link is
    centred where the point met the face, its face at the bank's height (0), and the belt
    behind it falls from its rear end to the run's first point."""
    from fmus.tracked_vehicle.terrain import ditch
    args = ditch(start=6.0, length=5.0, depth=0.2, ramp=0.0).kernel_args()
    p = 0.1524
    D = np.zeros(K.LAID_SLOTS)
    K.laid_link_lay(D, 0, 11.0, 1.0, -0.1, 1.0, 0.0, 10.4, 1.0, -0.22, p, *args)
    assert D[K.LAID_ON] == 1.0
    assert (D[K.LAID_X], D[K.LAID_Y]) == (11.0, 1.0)
    assert D[K.LAID_Z] == pytest.approx(0.0, abs=1e-9)
    assert (D[K.LAID_HX], D[K.LAID_HY]) == (1.0, 0.0)
    assert D[K.LAID_SLOPE] == pytest.approx(0.22 / (0.6 - 0.5 * p), rel=1e-9)


def test_the_belt_lays_a_link_on_the_far_wall_only_and_takes_it_up_behind_the_last_wheel():
    """Over a short ditch at 5 m/s: no link laid at the near edge (a face falling ahead), one a
    side on the far wall's edge, and taken up once the rear wheel has passed it; in the state
    image with the diagnostics."""
    from fmus.tracked_vehicle.terrain import ditch
    veh = create_vehicle(VehicleOptions(fidelity="superelement", soil="lete_sand",
                                        initial_speed=5.0,
                                        terrain=ditch(start=2.5, length=1.5, depth=0.2,
                                                      ramp=0.0)))
    n = veh._n_arms
    dl = K.d_laid(n, veh._model.roller_hubs.shape[0], veh._model.gp_side.shape[0])
    inputs = {"sprocket_torque_left": 2500.0, "sprocket_torque_right": 2500.0}
    laid = []
    for _ in range(150):
        veh.step(0.01, inputs)
        d = veh._diag
        laid.append([d[dl + K.LAID_SLOTS * s + K.LAID_ON] for s in range(2)]
                    + [d[dl + K.LAID_SLOTS * s + K.LAID_X] for s in range(2)]
                    + [d[dl + K.LAID_SLOTS * s + K.LAID_Z] for s in range(2)])
    laid = np.array(laid)
    for s in range(2):
        on = laid[:, s] > 0.0
        assert on.any() and not on[-1]  # laid, then taken up
        first = np.flatnonzero(on)[0]
        assert laid[first, 2 + s] == pytest.approx(4.0, abs=0.02)  # on the far wall
        assert laid[first, 4 + s] == pytest.approx(0.0, abs=1e-6)  # on the bank's top
        assert np.all(laid[on, 2 + s] == laid[first, 2 + s])  # fixed in the world


def _rigid_chord_file(tmp_path):
    """The shipped parameter file with ``belt_between_wheels = "rigid_chord"``."""
    from fmus.tracked_vehicle.superelement.model import SUPERELEMENT_DATA

    line = 'belt_between_wheels = "ntvpm"'
    text = SUPERELEMENT_DATA.read_text()
    assert line in text  # the shipped default
    path = tmp_path / "superelement_rigid_chord.toml"
    path.write_text(text.replace(line, 'belt_between_wheels = "rigid_chord"'))
    return path


def test_the_belt_between_wheels_is_data_a_rigid_chord_through_the_wheel_bottoms(tmp_path):
    """``[lower_run] belt_between_wheels`` picks the belt between two road wheels from the
    parameter file: "rigid_chord" lays no pressed link under a wheel, spreads the gap's points
    over the whole chord from wheel bottom to wheel bottom (at any arm angles they lie on
    that straight line, in their carriers' shares), covers the track width from the first
    wheel centre to the last, and gives the points no string (``gp_string``), while the end
    spans keep theirs; the default's gap points are strings. A belt the file misspells is
    refused with the key named."""
    from fmus.tracked_vehicle.errors import ParameterError
    from fmus.tracked_vehicle.superelement import create_superelement, load_superelement_parameters
    from fmus.tracked_vehicle.superelement.model import _wheel_centres

    path = _rigid_chord_file(tmp_path)
    assert load_superelement_parameters().belt_between_wheels == "ntvpm"
    prm = load_superelement_parameters(path)
    assert prm.belt_between_wheels == "rigid_chord"
    veh = create_superelement(VehicleOptions(fidelity="superelement", soil="asphalt",
                                             settle=False), parameters_file=path)
    m = veh._model
    c0, c1 = m.gp_carrier[:, 0], m.gp_carrier[:, 1]
    run = m.gp_via_belt.astype(bool)
    n_w = veh.data.n_wheels
    assert not (run & (c0 == c1)).any()  # no pressed link
    assert run.sum() == 2 * (n_w - 1) * prm.points_per_wheel_gap
    assert not m.gp_string[run].any()
    span = (c0 < 0) | (c1 < 0)
    assert span.any() and m.gp_string[span].all()
    drop = -m.gp_offset[run][0, 0, 2]
    theta = np.random.default_rng(7).uniform(-0.3, 0.3, K.N_ARMS)
    pts = veh._ground_point_positions(theta)
    bottom = _wheel_centres(m.arm_pivot, m.arm_wheel, theta) - np.array([0.0, 0.0, drop])
    for k in np.flatnonzero(run):
        lam = m.gp_weight[k, 1]
        assert np.allclose(pts[k], (1 - lam) * bottom[c0[k]] + lam * bottom[c1[k]], atol=1e-12)
    for side in (0, 1):
        area = m.gp_area[run & (m.gp_side == side)].sum()
        assert area == pytest.approx(m.track_width * veh._contact_length, rel=1e-12)
    default = create_vehicle(VehicleOptions(fidelity="superelement", soil="asphalt",
                                            settle=False))._model
    gap = default.gp_via_belt.astype(bool) & (default.gp_carrier[:, 0]
                                              != default.gp_carrier[:, 1])
    assert gap.sum() == run.sum() and default.gp_string[gap].all()
    bad = tmp_path / "misspelt.toml"
    bad.write_text(path.read_text().replace('"rigid_chord"', '"rigid"'))
    with pytest.raises(ParameterError, match=r"belt_between_wheels.*'ntvpm', 'rigid_chord'"):
        load_superelement_parameters(bad)


def test_a_rigid_chord_spreads_the_weight_like_a_plate_the_ntvpm_belt_presses_it_under_the_wheels(
        tmp_path):
    """Settled on level LETE sand both belts carry the weight (within the settle criterion).
    The rigid chord spreads it over the contact like a rigid plate: its mean sinkage is at
    least Bekker's plate sinkage z0 = (W / (2 b L) / (k_c / b + k_phi))^(1/n) (2.9 mm; with
    n < 1 any point lifted off, where the wheel bottoms stand at different heights, only
    deepens it) and its deepest point within 2 z0 (measured 4.5 mm, 1.6 z0). No string is
    solved (no point lengthens the belt's path). Wong's NTVPM belt between the wheels is a
    string softer than the soil under it: the links pressed under the wheels carry the
    weight and sink deeper than 2 z0 (measured 20 mm, 7 z0), and its gap points deflect."""
    soil = load_soil("lete_sand")
    from fmus.tracked_vehicle.superelement import create_superelement

    sinkage = {}
    for belt, path in (("ntvpm", None), ("rigid_chord", _rigid_chord_file(tmp_path))):
        options = VehicleOptions(fidelity="superelement", soil="lete_sand")
        veh = (create_superelement(options) if path is None
               else create_superelement(options, parameters_file=path))
        d = veh.diagnostics()
        assert d["ground_vertical_force"] == pytest.approx(d["weight"], rel=1e-3)
        out = veh.outputs()
        m = veh._model
        run = m.gp_via_belt.astype(bool)
        area = 2.0 * m.track_width * veh._contact_length
        z0 = (d["weight"] / area / (soil.k_c / m.track_width + soil.k_phi)) ** (1.0 / soil.n)
        path_grown = veh._diag[K.d_path(K.N_ARMS, m.roller_hubs.shape[0]):][:run.shape[0]]
        sinkage[belt] = (0.5 * (out["sinkage_left"] + out["sinkage_right"]), d["max_sinkage"],
                         z0, float(np.max(path_grown[run & m.gp_string.astype(bool)],
                                          initial=0.0)), float(np.max(path_grown[run])))
    mean, deepest, z0, _, grown = sinkage["rigid_chord"]
    assert z0 <= mean <= deepest < 2.0 * z0
    assert grown == 0.0
    assert sinkage["ntvpm"][1] > 2.0 * z0
    assert sinkage["ntvpm"][3] > 0.0  # the strings between the wheels deflect
