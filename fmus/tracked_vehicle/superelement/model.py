"""The super-element vehicle: same data, same ports and same API as the detailed model.

Chassis, road arms and wheels are bodies; each track is a force element (see
:mod:`.kernel`). Everything the vehicle data file holds is read from it, so the two
fidelities share one set of numbers; the few parameters only this model needs are in
``data/superelement.toml``.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..assembly import assemble
from ..bodies import N_SIDES
from ..conventions import GRAVITY, SLIP_SPEED_FLOOR, rotation_matrix
from ..errors import DataFileError, ParameterError, StepError
from ..inputs import InputHold, check_step
from ..options import VehicleOptions
from ..ports import INPUT_NAMES, output_names, rut_slots
from ..poses import BodyPoses
from ..settling import SettleCriterion, SettleReport, settle
from ..soil.library import load_soil
from ..soil.parameters import (
    F_COHESION,
    F_DAMPING,
    F_FIRM_DAMPING,
    F_FIRM_MU,
    F_FIRM_STIFFNESS,
    F_K_C,
    F_K_LATERAL,
    F_K_PHI,
    F_K_SHEAR,
    F_LAW,
    F_N,
    F_TAN_PHI,
    F_TOE_STIFFNESS,
    LAW_BEKKER,
    LAW_FIRM,
    SoilParameters,
    soil_table,
)
from ..state_image import StateImage
from ..terrain import Terrain, flat
from ..terrain.ground_memory import GroundMemory, start_memory
from ..terrain.memory_kernel import TILE
from ..terrain.rut_outputs import RUT_BAND, RUT_GAP, RUT_PROFILE_STATIONS, RUT_WIDTH_SHARE
from ..vehicle_data import VehicleData, load_vehicle
from . import kernel as K
from .display import DisplayGeometry
from .display import body_poses as display_poses
from .stepping import DIVERGED, GROW, OVERFLOWED, StepPack, hold_pack, step_held

SUPERELEMENT_DATA = Path(__file__).resolve().parent.parent / "data" / "superelement.toml"

#: artificial damping rate while settling [1/s] (the lumped hull on its wheel stations
#: relaxes faster than the detailed chain, which rings at 3 1/s and over-damps above it)
RELAX_RATE = 8.0
_MAY_BE_ZERO = ("resistance_per_speed", "resistance_at_rest", "points_per_end_span",
                "points_per_end_wheel_arc", "points_per_wheel_arc", "pad_relaxation_time")
#: most ground points a data file may ask for on one span or arc (the shipped file uses 8;
#: each point costs every step, and the layout is built from the counts)
MAX_POINTS_PER_SPAN = 64
#: the belts between two road wheels a parameter file may choose (``lower_run``
#: ``belt_between_wheels``; see ``data/superelement.toml``)
BELTS_BETWEEN_WHEELS = ("ntvpm", "rigid_chord")
#: half length of the tangent chord that gives an end-wheel arc point its face normal [m]
ARC_CHORD_HALF = 0.01
#: [m] how far from its ground point a point's ray may meet the ground (on a wall or a
#: step face), for the ground memory's tile reservation
RAY_REACH = 0.5


@dataclass(frozen=True)
class SuperelementParameters:
    """Parameters of the super-element model that are not in the vehicle data.

    Attributes
    ----------
    belt_between_wheels : str
        The belt between two neighbouring road wheels (one of :data:`BELTS_BETWEEN_WHEELS`):
        ``"ntvpm"``, a link pressed by each wheel and a string in tension between them (Wong's
        NTVPM), or ``"rigid_chord"``, a rigid straight chord from wheel bottom to wheel
        bottom, its points spread over the whole chord.
    points_per_wheel_gap : int
        Ground points on the belt between two neighbouring road wheels.
    points_per_end_span : int
        Ground points on each span from the first or last road wheel up to the sprocket or
        idler.
    points_per_end_wheel_arc : int
        Ground points on the belt wrapped round the first and last road wheel, between the
        lower run and the end span.
    end_wheel_arc_clearance : float
        Height above the wheel's bottom where those points start [m] (also where the
        ``points_per_wheel_arc`` start).
    points_per_wheel_arc : int
        Ground points on each rim arc of a road wheel that no end span wraps: ahead of and
        behind every wheel except the outward sides of the first and last, where the belt
        runs up to the sprocket or idler.
    wheel_arc_angle : float
        How far up the rim those arcs reach, from the wheel's bottom [rad].
    min_contact_distance : float
        Floor of the contact distance X in the shear transport [m].
    resistance_at_rest, resistance_per_speed : float
        Internal track resistance coefficient f = a + b·|v_t| [-], [s/m].
    brake_regularisation : float
        Sprocket speed of the brake's linear region [rad/s].
    pad_shear_displacement : float
        On firm ground: shear displacement of the track pads in which the friction builds up
        (Janosi K of the firm-ground shear) [m].
    pad_relaxation_time : float
        On firm ground: the pads' hysteresis as a Kelvin-Voigt time, damping / stiffness [s].
    max_internal_step : float
        Largest default internal step [s].
    step_times_frequency : float
        h·ω of the default step for the fastest wheel-station mode [-].
    """

    belt_between_wheels: str
    points_per_wheel_gap: int
    points_per_end_span: int
    points_per_end_wheel_arc: int
    end_wheel_arc_clearance: float
    points_per_wheel_arc: int
    wheel_arc_angle: float
    min_contact_distance: float
    resistance_at_rest: float
    resistance_per_speed: float
    brake_regularisation: float
    pad_shear_displacement: float
    pad_relaxation_time: float
    max_internal_step: float
    step_times_frequency: float


def load_superelement_parameters(path: str | Path = SUPERELEMENT_DATA) -> SuperelementParameters:
    """Read and check the super-element parameter file.

    Parameters
    ----------
    path : str or Path
        TOML file (default: the shipped ``data/superelement.toml``).
    """
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError as exc:
        raise DataFileError(str(path), "file not found") from exc
    except tomllib.TOMLDecodeError as exc:
        raise DataFileError(str(path), f"TOML syntax error: {exc}") from exc
    spec = {
        ("lower_run", "points_per_wheel_gap"): "points_per_wheel_gap",
        ("lower_run", "points_per_end_span"): "points_per_end_span",
        ("lower_run", "points_per_end_wheel_arc"): "points_per_end_wheel_arc",
        ("lower_run", "end_wheel_arc_clearance_m"): "end_wheel_arc_clearance",
        ("lower_run", "points_per_wheel_arc"): "points_per_wheel_arc",
        ("lower_run", "wheel_arc_angle_deg"): "wheel_arc_angle",
        ("lower_run", "min_contact_distance_m"): "min_contact_distance",
        ("track_resistance", "coefficient_at_rest"): "resistance_at_rest",
        ("track_resistance", "coefficient_per_speed_s_per_m"): "resistance_per_speed",
        ("brake", "regularisation_speed_rad_per_s"): "brake_regularisation",
        ("firm_ground", "pad_shear_displacement_m"): "pad_shear_displacement",
        ("firm_ground", "pad_relaxation_time_s"): "pad_relaxation_time",
        ("integration", "max_internal_step_s"): "max_internal_step",
        ("integration", "step_times_frequency"): "step_times_frequency",
    }
    choices = {("lower_run", "belt_between_wheels"): ("belt_between_wheels",
                                                      BELTS_BETWEEN_WHEELS)}
    known = {sec: {k for s, k in [*spec, *choices] if s == sec} for sec, _ in spec}
    for section, table in raw.items():
        if section not in known:
            raise DataFileError(str(path), f"unknown section [{section}]; expected one of "
                                f"{sorted(known)}")
        for key in table:
            if key not in known[section]:
                raise DataFileError(str(path), f"unknown key '{section}.{key}'")
    values: dict[str, float | str] = {}
    for (section, key), (name, allowed) in choices.items():
        value = raw.get(section, {}).get(key)
        if value is None:
            raise DataFileError(str(path), f"missing key '{section}.{key}'")
        if value not in allowed:
            raise ParameterError(str(path), f"{section}.{key}",
                                 f"must be one of {', '.join(map(repr, allowed))}, got {value!r}")
        values[name] = value
    for (section, key), name in spec.items():
        try:
            value = raw[section][key]
        except KeyError as exc:
            raise DataFileError(str(path), f"missing key '{section}.{key}'") from exc
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(str(path), f"{section}.{key}", f"must be a number, got {value!r}")
        if not math.isfinite(value) or value < 0 or (value == 0 and name not in _MAY_BE_ZERO):
            raise ParameterError(str(path), f"{section}.{key}",
                                 f"must be finite and positive, got {value!r}")
        values[name] = value
    for name in ("points_per_wheel_gap", "points_per_end_span", "points_per_end_wheel_arc",
                 "points_per_wheel_arc"):
        if int(values[name]) != values[name]:
            raise ParameterError(str(path), f"lower_run.{name}", "must be an integer")
        if values[name] > MAX_POINTS_PER_SPAN:  # bounded before any point is laid out
            raise ParameterError(str(path), f"lower_run.{name}",
                                 f"must be at most {MAX_POINTS_PER_SPAN}, got {values[name]!r}")
        values[name] = int(values[name])
    if values["wheel_arc_angle"] > 90.0:
        raise ParameterError(str(path), "lower_run.wheel_arc_angle_deg",
                             f"must be at most 90 (the wheel centre's height), got "
                             f"{values['wheel_arc_angle']!r}")
    values["wheel_arc_angle"] = math.radians(values["wheel_arc_angle"])
    return SuperelementParameters(**values)  # type: ignore[arg-type]


class SuperelementVehicle:
    """Tracked vehicle with each track reduced to a force element.

    Parameters
    ----------
    data : VehicleData
        Vehicle data (the same file the detailed model reads).
    terrain : Terrain
        Ground surface and soil regions.
    soils : sequence of SoilParameters
        Soil rows: index 0 the default soil, then one per terrain soil patch.
    params : SuperelementParameters
        Model-specific parameters.
    options : VehicleOptions
        Start pose and speed, internal step (None = derived from the data, see
        :meth:`default_step`) and whether to settle first.

    Diagnostics beside :data:`~..vehicle.DIAGNOSTIC_KEYS`: ``traction_left``,
    ``traction_right`` (ground shear force along the heading per side) and
    ``compaction_resistance`` (Bekker's, both sides) [N]; ``roller_load_<side>_<k>`` [N] on
    each support roller: the belt's wrap force on it (when the taut envelope touches it) plus
    the weight of the top run over its share of the span (the top run is lumped into the
    hull, so this is the load its links put on the roller at rest).
    """

    fidelity = "superelement"

    def __init__(self, data: VehicleData, terrain: Terrain, soils: list[SoilParameters],
                 params: SuperelementParameters, options: VehicleOptions) -> None:
        self.data = data
        self.terrain = terrain
        self.params = params
        #: output ports of this vehicle (the wheel loads follow its station count)
        self.output_names: tuple[str, ...] = output_names(data.n_wheels)
        self._rut_slots = rut_slots(self.output_names)
        self._mass_slot = self.output_names.index("vehicle_mass")
        self._n_arms = N_SIDES * data.n_wheels
        table = _firm_ground_as_janosi(soil_table(soils), params.pad_shear_displacement)
        memory = start_memory(options.shear_memory, options.ground_state)
        if memory is not None and memory.n_tiles == 0 and np.all(table[:, F_FIRM_MU] > 0.0):
            memory = None  # firm ground does not deform: nothing to remember
        self.memory = memory
        self._boxes: np.ndarray | None = None  # see _point_boxes
        self._rut_rear_x: np.ndarray | None = None
        self._rut_depth_slots = np.array(self._rut_slots.depth, dtype=np.int64)
        self._rut_profile_starts = np.array([sl.start for sl in self._rut_slots.profile],
                                            dtype=np.int64)
        self._ground = K.Ground(*terrain.kernel_args(), terrain.patches, table,
                                (memory or GroundMemory()).field, memory is not None,
                                terrain.height_bound())
        self._field_fields = tuple(self._ground.field)  # see kernel.advance
        self._build(data, params)
        self.critical_step = 2.0 / self._fastest_mode(soils)
        h = self.default_step(soils) if options.internal_step is None else float(
            options.internal_step)
        if not (math.isfinite(h) and 0.0 < h < self.critical_step):
            raise ParameterError("superelement", "internal_step",
                                 f"must be positive and below the stability limit "
                                 f"{self.critical_step:.3g} s of the stiffest wheel-station mode "
                                 f"(wheel on the ground or on its bump stop), got {h!r}")
        self.internal_step = h
        self._hold = InputHold()
        self._out = np.zeros(len(self.output_names))
        self._out[self._mass_slot] = self._vehicle_mass
        self._constant_outputs = self._model_ports_constant()
        self._time = 0.0
        self._x = self._initial_state(tuple(options.initial_position), options.initial_yaw)
        self._diag = np.zeros(K.n_diagnostics(self._n_arms, N_SIDES * data.n_rollers,
                                              self._model.gp_side.shape[0]))
        self._hold_step()
        self.settle_report: SettleReport | None = None
        if options.settle:
            self.settle()
        if options.initial_speed:
            self.start_rolling(float(options.initial_speed))

    # ------------------------------------------------------------------ construction
    def _build(self, data: VehicleData, params: SuperelementParameters) -> None:
        g = data.geometry
        bodies, index, report = assemble(data)
        self._assembly_report = report
        # Lumped chassis: hull, sprockets, idlers and the links off the ground (rigid with the
        # hull). The links of the lower run between the first and last wheel lie on the ground
        # and follow the wheels: each goes to the road wheel nearest to it. So do the top-run
        # links that rest on a road wheel's top (no rollers under them, as on the M113): they
        # ride up and down with the wheel, not with the hull.
        link_rows = np.arange(index.links[0].start, index.links[1].stop)
        ground_link, nearest_arm = self._ground_run_links(data, bodies.r[link_rows]
                                                          - bodies.r[index.chassis])
        top_arm, _ = self._top_run_supports(data, bodies, index)
        on_arm = ground_link | (top_arm >= 0)
        arm_of_link = np.where(ground_link, nearest_arm, top_arm)
        rows = [index.chassis, *index.sprockets, *index.idlers, *index.rollers.ravel().tolist(),
                *link_rows[~on_arm].tolist()]
        link_mass_on_arm = np.bincount(arm_of_link[on_arm], minlength=self._n_arms) * (
            data.track.link_mass)
        m = bodies.mass[rows]
        r = bodies.r[rows]
        mass = float(m.sum())
        com = (m[:, None] * r).sum(0) / mass
        rot = rotation_matrix(bodies.q[rows])
        inertia = np.zeros((3, 3))
        for k in range(len(rows)):  # assembly, not the hot path
            body = rot[k] @ np.diag(bodies.inertia[rows[k]]) @ rot[k].T
            d = r[k] - com
            inertia += body + m[k] * (d @ d * np.eye(3) - np.outer(d, d))
        hull_com = bodies.r[index.chassis]
        # Everything below is relative to the lumped mass centre, chassis axes.
        shift = com - hull_com  # chassis frame == world axes at assembly (level, yaw 0)

        self._vehicle_mass = data.total_mass
        pad = data.track.inner_face_height + data.track.ground_face_height
        m_track = data.track.link_mass * np.array(data.track.n_links, dtype=float)
        rw = data.road_wheels
        idl = data.idler
        sr = data.support_rollers
        j_rollers = 0.0 if sr is None else (
            data.n_rollers * sr.inertia[1] * (g.pitch_radius / sr.radius) ** 2)
        drive_inertia = np.array([data.sprocket.inertia[1]
                                  + data.n_wheels * rw.inertia[1] * (g.pitch_radius
                                                                     / rw.radius) ** 2
                                  + idl.inertia[1] * (g.pitch_radius / idl.radius) ** 2
                                  + j_rollers
                                  + m_track[s] * g.pitch_radius**2 for s in range(N_SIDES)])
        k_tensioner = data.tensioner.stiffness / 4.0  # idler travel δ lengthens the belt by 2δ
        k_stretch = 2.0 * data.pins.stiffness / max(data.track.n_links)  # pins in series
        hubs = np.zeros((N_SIDES, 2, 3))
        hubs[:, 0] = g.sprocket_hub_chassis - shift
        hubs[:, 1] = (g.idler_hub_chassis - shift
                      + report.idler_offset[:, None] * g.tensioner_direction[None, :])
        arms = self._arm_fields(data, shift, link_mass_on_arm)
        dp = data.dampers
        points = self._lower_run_points(data, params, arms, hubs, rw.radius + pad)
        roller_hubs = g.roller_hub_chassis.reshape(-1, 3) - shift
        belt = self._belt_order(data, arms, hubs, roller_hubs)
        self._roller_weight = self._top_run_shares(data, bodies, index)
        model = K.TreeModel(
            mass=mass, inertia=np.diag(inertia).copy(), gravity=GRAVITY,
            # the belt moves N p per sprocket turn: the chain radius, as the detailed slip
            hitch=g.hitch_chassis - shift, pitch_radius=float(g.chain_radius),
            drive_inertia=drive_inertia, hubs=hubs,
            belt_radius_sprocket=float(g.pitch_radius),
            belt_radius_wheel=float(g.wheel_pin_radius),
            belt_radius_idler=float(g.idler_pin_radius),
            belt_tension0=float(g.design_track_tension), belt_length0=np.zeros(N_SIDES),
            belt_stiffness=1.0 / (1.0 / k_tensioner + 1.0 / k_stretch),
            resistance_at_rest=float(params.resistance_at_rest),
            resistance_per_speed=float(params.resistance_per_speed),
            resistance_weight=0.5 * self._vehicle_mass * GRAVITY,
            brake_speed=float(params.brake_regularisation),
            track_width=float(data.track.width),
            min_contact_distance=float(params.min_contact_distance),
            pad_relaxation_time=float(params.pad_relaxation_time),
            damper_speed=np.array(dp.velocity, dtype=np.float64),
            damper_force=np.array(dp.force, dtype=np.float64),
            roller_hubs=np.ascontiguousarray(roller_hubs.reshape(-1, 3)),
            belt_radius_roller=float(g.roller_pin_radius),
            laid_link_length=float(data.track.pitch),
            **belt, **arms, **points)
        self._hull_offset = -shift
        self._display = DisplayGeometry.build(data, shift, arms["arm_pivot"],
                                              arms["arm_wheel"], hubs)
        self._track_centre_y = np.array([data.track_y, -data.track_y]) - shift[1]
        # Reference belt lengths at the design attitude.
        self._model = model._replace(belt_length0=np.array(
            [K.belt_length(s, np.zeros(self._n_arms), model) for s in range(N_SIDES)]))
        # parameters, terrain and work arrays of the compiled step (see kernel.advance)
        self._packed = K.pack_kernel(self._model, self._ground)

    @staticmethod
    def _belt_order(data: VehicleData, arms: dict[str, np.ndarray], hubs: np.ndarray,
                    roller_hubs: np.ndarray) -> dict[str, np.ndarray]:
        """``belt_kind``/``belt_ref`` of :class:`~.kernel.TreeModel`: each side's circles
        counter-clockwise in the (−x, z) plane, i.e. the sprocket, then (front drive) the
        road wheels front to rear, the idler, the rollers rear to front, or (rear drive) the
        rollers rear to front, the idler, the road wheels front to rear."""
        n_w, n_r = data.n_wheels, data.n_rollers
        kinds, refs = [], []
        for s in range(N_SIDES):
            wheels = sorted(range(n_w * s, n_w * (s + 1)),
                            key=lambda a: -(arms["arm_pivot"][a, 0] + arms["arm_wheel"][a, 0]))
            rollers = sorted(range(n_r * s, n_r * (s + 1)), key=lambda r: roller_hubs[r, 0])
            lower = [(2, a) for a in wheels]
            upper = [(3, r) for r in rollers]
            order = ([(0, 0), *lower, (1, 0), *upper] if data.front_drive
                     else [(0, 0), *upper, (1, 0), *lower])
            kinds.append([k for k, _ in order])
            refs.append([r for _, r in order])
        return {"belt_kind": np.array(kinds, dtype=np.int64),
                "belt_ref": np.array(refs, dtype=np.int64)}

    @staticmethod
    def _top_run_supports(data: VehicleData, bodies: object,
                          index: object) -> tuple[np.ndarray, np.ndarray]:
        """What carries each assembled top-run link: a road wheel's top or a support roller.

        The assembly hangs the top run at the design tension over the sprocket, the idler,
        the rollers and the road-wheel tops it meets (:mod:`~..assembly`). A wheel carries
        the top run where the hanging run's link centres, interpolated at the wheel centre,
        pass within half a chord depth p²/(16 R) of the top of its pin circle: on a wheel
        the run rests on they are within ±2 mm of it (a link lying over the top is tangent
        to the support circle), and a run that only nears a wheel clears it by about a
        chord depth (8.7 mm on the M113) or more. Each top-run link (inner face down,
        between the idler and the sprocket) goes to the nearest support along x. On the
        M113 that is stations 2-4, as in the detailed model settled on asphalt (its top run
        clears stations 1 and 5 by 3-4 cm).

        Returns
        -------
        arm, roller : ndarray of int, shape (links of both tracks,)
            Arm index of the road wheel carrying the link, or the row of ``roller_hubs``
            of its roller; −1 where it is not (the link is on the sprocket, the idler or
            not on the top run).
        """
        g = data.geometry
        n_w, n_r = data.n_wheels, data.n_rollers
        rot = rotation_matrix(bodies.q)
        ch = index.chassis
        n_links = sum(data.track.n_links)
        arm = np.full(n_links, -1, dtype=np.int64)
        roller = np.full(n_links, -1, dtype=np.int64)
        reach = data.track.pitch**2 / (16.0 * g.wheel_pin_radius)
        lo, hi = sorted((data.idler.centre_x, data.sprocket.centre_x))
        first = index.links[0].start
        for s in range(N_SIDES):
            sl = index.links[s]
            rel = bodies.r[sl] - bodies.r[ch]
            top = ((rot[sl][:, 2, 2] < -0.5)                     # z' (to the wheels) points down
                   & (rel[:, 0] + g.chassis_com_ref[0] > lo)
                   & (rel[:, 0] + g.chassis_com_ref[0] < hi))
            x_top = rel[top, 0]
            order = np.argsort(x_top)
            wheels = g.wheel_centre_chassis[s]
            z_run = np.interp(wheels[:, 0], x_top[order], rel[top, 2][order])
            carries = z_run - (wheels[:, 2] + g.wheel_pin_radius) < reach
            x_supports = np.concatenate([
                [data.sprocket.centre_x - g.chassis_com_ref[0],
                 data.idler.centre_x - g.chassis_com_ref[0]],
                g.roller_hub_chassis[s, :, 0] if n_r else np.zeros(0),
                wheels[carries, 0]])
            kind = np.concatenate([[-1, -1], n_r * s + np.arange(n_r),
                                   n_w * s + np.flatnonzero(carries)])
            nearest = np.argmin(np.abs(x_top[:, None] - x_supports[None, :]), axis=1)
            rows = np.flatnonzero(top) + sl.start - first
            on_roller = (nearest >= 2) & (nearest < 2 + n_r)
            on_wheel = nearest >= 2 + n_r
            roller[rows[on_roller]] = kind[nearest[on_roller]]
            arm[rows[on_wheel]] = kind[nearest[on_wheel]]
        return arm, roller

    def _top_run_shares(self, data: VehicleData, bodies: object, index: object) -> np.ndarray:
        """Weight of the top run [N] each support roller carries at rest: its links' weight
        (:meth:`_top_run_supports`)."""
        _, roller = self._top_run_supports(data, bodies, index)
        counts = np.bincount(roller[roller >= 0], minlength=N_SIDES * data.n_rollers)
        return counts * data.track.link_mass * GRAVITY

    @staticmethod
    def _arm_fields(data: VehicleData, shift: np.ndarray,
                    link_mass_on_arm: np.ndarray) -> dict[str, np.ndarray | float]:
        """The ``arm_*`` and suspension fields of :class:`~.kernel.TreeModel`, one row per arm
        (arm n_w s + i: wheel station i of side s), relative to the lumped mass centre."""
        g = data.geometry
        rw = data.road_wheels
        tb = data.torsion_bar
        bs = data.bump_stops
        n_w = data.n_wheels
        n = N_SIDES * n_w
        f: dict[str, np.ndarray | float] = {
            name: np.zeros((n, 3)) for name in ("arm_pivot", "arm_com", "arm_wheel",
                                                "arm_inertia", "damper_arm", "damper_chassis")}
        f["arm_mass"] = np.zeros(n)
        f["has_damper"] = np.zeros(n, dtype=np.bool_)
        for s in range(N_SIDES):
            for i in range(n_w):
                a = n_w * s + i
                pivot = g.arm_pivot_chassis[s, i] - shift
                wheel = g.wheel_centre_chassis[s, i] - shift
                arm_com = g.arm_com_chassis[s, i] - shift
                ma, mw = data.road_arms.mass, rw.mass + link_mass_on_arm[a]
                c = (ma * arm_com + mw * wheel) / (ma + mw)
                j = (np.array(data.road_arms.inertia) + np.array(rw.inertia)
                     + ma * _parallel(arm_com - c) + mw * _parallel(wheel - c))
                f["arm_pivot"][a] = pivot
                f["arm_com"][a] = c - pivot
                f["arm_wheel"][a] = wheel - pivot
                f["arm_mass"][a] = ma + mw
                f["arm_inertia"][a] = j
                if g.damper_mask[s, i]:
                    f["has_damper"][a] = True
                    arm_pt = g.damper_arm_point[s, i] + g.arm_com_chassis[s, i] - shift
                    f["damper_arm"][a] = arm_pt - pivot
                    f["damper_chassis"][a] = g.damper_chassis_point[s, i] - shift
        for name, per_station in (("bar_rate", tb.station_stiffness),
                                  ("bar_damping", tb.station_damping),
                                  ("bar_preload", tb.station_preload)):
            f[name] = np.tile(np.array(per_station, dtype=np.float64), N_SIDES)
        for name, value in (("jounce_angle", bs.jounce_angle),
                            ("rebound_angle", -abs(bs.rebound_angle)),
                            ("jounce_stiffness", bs.jounce_stiffness),
                            ("rebound_stiffness", bs.rebound_stiffness),
                            ("stop_damping", bs.damping)):
            f[name] = float(value)
        return f

    @staticmethod
    def _ground_run_links(data: VehicleData, rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Which assembled links lie on the lower run between the first and last road wheel,
        and the arm index of the wheel nearest to each.

        Parameters
        ----------
        data : VehicleData
            Vehicle data.
        rel : numpy.ndarray
            Link positions relative to the hull mass centre at assembly (level, heading +x),
            left track first [m].
        """
        g = data.geometry
        n_left = data.track.n_links[0]
        side = np.where(np.arange(rel.shape[0]) < n_left, 0, 1)
        xw = g.wheel_centre_chassis[:, :, 0][side]  # (n_links, n_wheels)
        zw = g.wheel_centre_chassis[:, :, 2][side]
        half = 0.5 * data.track.pitch
        ground = ((rel[:, 2] < zw.min(axis=1)) & (rel[:, 0] <= xw.max(axis=1) + half)
                  & (rel[:, 0] >= xw.min(axis=1) - half))
        nearest = data.n_wheels * side + np.argmin(np.abs(xw - rel[:, :1]), axis=1)
        return ground, nearest

    def _lower_run_points(self, data: VehicleData, params: SuperelementParameters,
                          arms: dict[str, np.ndarray], hubs: np.ndarray,
                          drop: float) -> dict[str, np.ndarray]:
        """The track ground points (``gp_*`` fields of :class:`~.kernel.TreeModel`) and the
        drive ends (``end_*``), chassis frame relative to the lumped mass centre, at the design
        attitude.

        Parameters
        ----------
        data : VehicleData
            Vehicle data.
        params : SuperelementParameters
            Points per wheel gap and per end span.
        arms : dict
            The ``arm_*`` fields (pivots and wheel centres).
        hubs : numpy.ndarray
            Sprocket and idler hubs (side, circle, 3) [m].
        drop : float
            Wheel centre to the track's ground face [m].
        """
        g = data.geometry
        width = data.track.width
        gap_n, end_n = params.points_per_wheel_gap, params.points_per_end_span
        arc_n, arc_clear = params.points_per_end_wheel_arc, params.end_wheel_arc_clearance
        face = data.track.ground_face_height  # pitch line to ground face [m]
        pitch = data.track.pitch
        ntvpm = params.belt_between_wheels == "ntvpm"
        rigid: set[int] = set()  # the rows of rigid chords' points (no string)
        rows: list[tuple] = []
        end_arm = np.zeros(N_SIDES, dtype=np.int64)
        end_sign = np.zeros(N_SIDES)
        end_sprocket = np.zeros((N_SIDES, 3))
        end_wheel = np.zeros((N_SIDES, 3))
        wheels = _wheel_centres(arms["arm_pivot"], arms["arm_wheel"], np.zeros(self._n_arms))
        below = np.array([0.0, 0.0, -drop])
        n_w = data.n_wheels
        for s in range(N_SIDES):
            order = [n_w * s + i for i in range(n_w)]
            order.sort(key=lambda a: -wheels[a, 0])  # front to rear
            x_front = wheels[order[0], 0]
            if ntvpm:
                # under each wheel, the link it presses: rigid with the wheel's bottom (a short
                # chord along the hull's x gives it the wheel's tangent as its face)
                half = np.array([ARC_CHORD_HALF, 0.0, 0.0])
                for a in order:
                    rows.append((s, a, a, 0.5, below + half, below - half,
                                 x_front - wheels[a, 0], width * pitch, True, False))
            # between two wheels, belt on a string from wheel bottom to wheel bottom: points
            # spread over the free span between the two pressed links; or (rigid_chord) a
            # rigid chord from wheel bottom to wheel bottom, its points spread over all of it
            for a0, a1 in itertools.pairwise(order):
                gap = wheels[a0, 0] - wheels[a1, 0]
                free = gap - pitch if ntvpm else gap
                if free <= 0.0:
                    raise ParameterError(data.source, "road_wheels.centre_x_*_m",
                                         f"road wheels {a0} and {a1} are {gap:.3f} m apart, "
                                         f"not more than a track pitch ({pitch:.4f} m)")
                for k in range(gap_n):
                    lam = ((0.5 * pitch + (k + 0.5) * free / gap_n) / gap if ntvpm
                           else (k + 0.5) / gap_n)
                    x_pt = (1 - lam) * wheels[a0, 0] + lam * wheels[a1, 0]
                    rows.append((s, a0, a1, lam, below, below, x_front - x_pt,
                                 width * free / gap_n, True, False))
                    if not ntvpm:
                        rigid.add(len(rows) - 1)
            self._contact_length = x_front - wheels[order[-1], 0]
            # spans from the front and rear wheel up to the hull circle on that end
            radius = (g.pitch_radius, g.idler_pin_radius)
            end = sorted(range(2), key=lambda c: -hubs[s, c, 0])  # front circle first
            for circle, arm, rear in ((end[0], order[0], False), (end[1], order[-1], True)):
                hub = hubs[s, circle]
                r_hub = radius[circle] + face
                r_wheel = drop
                d = wheels[arm, [0, 2]] - hub[[0, 2]]
                length = float(np.hypot(*d))
                e = d / length
                perp = np.array([e[1], -e[0]])
                perp = perp if perp[1] < 0 else -perp  # outward: down, off the hull
                sin_b = (r_hub - r_wheel) / length
                n = math.sqrt(1 - sin_b**2) * perp + sin_b * e
                on_hub = np.array([hub[0] + r_hub * n[0], wheels[arm, 1], hub[2] + r_hub * n[1]])
                on_wheel = np.array([r_wheel * n[0], 0.0, r_wheel * n[1]])
                span = length * math.sqrt(1 - sin_b**2)
                if circle == 0:  # the sprocket: the run's lengthwise shear goes this way
                    end_arm[s] = arm
                    end_sign[s] = 1.0 if circle == end[0] else -1.0
                    end_sprocket[s] = on_hub
                    end_wheel[s] = on_wheel
                for k in range(end_n):
                    lam = (k + 0.5) / end_n
                    # contact distance: behind the run for the rear span, none ahead of it
                    x_pt = self._contact_length + (1 - lam) * span if rear else 0.0
                    rows.append((s, -1, arm, lam, on_hub, on_wheel, x_pt, width * span / end_n,
                                 False, True))
                rows.extend(self._arc_rows(s, arm, math.copysign(1.0, float(n[0])),
                                           math.atan2(abs(float(n[0])), -float(n[1])),
                                           r_wheel, arc_n, arc_clear, width, pitch,
                                           self._contact_length if rear else 0.0, True))
            # the rims no end span wraps: ahead of and behind each wheel, where an edge (a
            # wall's top, a step) presses the belt onto the wheel before it reaches the
            # pressed link under it, as the link chain is pressed onto the rim
            for i, a in enumerate(order):
                for ahead in (1.0, -1.0):
                    if (i == 0 and ahead > 0.0) or (i == n_w - 1 and ahead < 0.0):
                        continue  # the end span's wrap (above)
                    rows.extend(self._arc_rows(s, a, ahead, params.wheel_arc_angle, drop,
                                               params.points_per_wheel_arc, arc_clear, width,
                                               pitch, x_front - wheels[a, 0], False))
        side, c0, c1, lam, off0, off1, x_contact, area, via_belt, relief = zip(*rows,
                                                                               strict=True)
        lam_a = np.array(lam)
        out = {"gp_side": np.array(side, dtype=np.int64),
               "gp_carrier": np.stack([c0, c1], axis=1).astype(np.int64),
               "gp_weight": np.stack([1.0 - lam_a, lam_a], axis=1),
               "gp_offset": np.stack([np.array(off0), np.array(off1)], axis=1),
               "gp_contact_distance": np.array(x_contact, dtype=np.float64),
               "gp_area": np.array(area, dtype=np.float64),
               "gp_via_belt": np.array(via_belt, dtype=np.bool_),
               "gp_entry": np.zeros(len(rows)),
               "gp_relief": np.array(relief, dtype=np.bool_),
               # a string: belt between two carriers (end spans, the NTVPM's wheel gaps)
               "gp_string": np.array([c0[k] != c1[k] and k not in rigid
                                      for k in range(len(rows))], dtype=np.bool_),
               "end_arm": end_arm, "end_sign": end_sign, "end_sprocket": end_sprocket,
               "end_wheel": end_wheel}
        for s in range(N_SIDES):  # where the run meets new soil, going forward and backward
            run = np.flatnonzero((out["gp_side"] == s) & out["gp_via_belt"])
            x_run = out["gp_contact_distance"][run]
            out["gp_entry"][run[np.argmin(x_run)]] = 1.0
            out["gp_entry"][run[np.argmax(x_run)]] = -1.0
        return out

    @staticmethod
    def _arc_rows(s: int, arm: int, side: float, wrap: float, r_wheel: float, count: int,
                  clearance: float, width: float, pitch: float, x_contact: float,
                  relief: bool) -> list[tuple]:
        """Ground points on the belt wrapped round a road wheel, ahead of it (``side`` +1)
        or behind it (−1), from ``clearance`` [m] above the wheel's bottom up to ``wrap``
        [rad] from the bottom (an end wheel: the end span's tangent point); none if the wrap
        does not rise that high.

        On a rise the wheel's wrap meets the edge before the chord behind it, as the link
        chain does: the edge presses the belt towards the wheel centre, which lifts the
        wheel. Each point is a short chord tangent to the belt circle (both ends on the
        wheel), so its face normal is the wheel's radius and it has no string of its own.
        ``relief``: the point presses only soil deeper than the run's sinkage under the
        wheel (an end wheel's wrap, see :class:`~.kernel.TreeModel` ``gp_relief``).

        The points share the arc's belt face, but never less than one link's: the belt is
        rigid links a ``pitch`` long, and an edge that meets a shorter arc presses the whole
        link lying there onto it (the M113's front wrap, 17-25 deg of a 0.35 m circle, is
        5 cm of belt: its two points bore an edge on 0.009 m² each, a link's face is
        0.058 m², and cut the shipped ditch's far wall 14 cm deep where the detailed
        model's chain, lying on it, cut 6-7 cm).
        """
        start = math.acos(max(1.0 - clearance / r_wheel, -1.0))
        rows: list[tuple] = []
        if start >= wrap:
            return rows
        for k in range(count):
            phi = start + (wrap - start) * (k + 0.5) / count
            d = np.array([side * math.sin(phi), 0.0, -math.cos(phi)]) * r_wheel
            tangent = np.array([math.cos(phi), 0.0, side * math.sin(phi)]) * ARC_CHORD_HALF
            area = width * max(r_wheel * (wrap - start), pitch) / count
            rows.append((s, arm, arm, 0.5, d + tangent, d - tangent, x_contact, area, False,
                         relief))
        return rows

    def _ground_point_positions(self, theta: np.ndarray) -> np.ndarray:
        """Chassis-frame positions of the ground points at arm angles ``theta`` [rad]."""
        m = self._model
        wheels = _wheel_centres(m.arm_pivot, m.arm_wheel, theta)
        out = np.zeros((m.gp_side.shape[0], 3))
        for e in range(2):
            arm = m.gp_carrier[:, e]
            base = np.where((arm >= 0)[:, None], wheels[arm], 0.0)  # hull points: offset only
            out += m.gp_weight[:, e, None] * (base + m.gp_offset[:, e])
        return out

    def _fastest_mode(self, soils: list[SoilParameters]) -> float:
        """Highest wheel-station angular frequency [rad/s]: a wheel on the ground under its
        static load (contact stiffness of its share of the run) or on the jounce stop."""
        m = self._model
        arm = m.arm_wheel
        lever = np.hypot(arm[:, 0], arm[:, 2])
        com = m.arm_com
        i_pivot = m.arm_inertia[:, 1] + m.arm_mass * (com[:, 0] ** 2 + com[:, 2] ** 2)
        m_wheel = float(np.min(i_pivot / lever**2))  # effective mass at the wheel [kg]
        # contact area of each wheel: the link it presses (the belt between the wheels is a
        # string in series with the soil, far softer; the ends are clear of level ground),
        # under the wheel's share of the weight
        pressed = m.gp_via_belt & (m.gp_carrier[:, 0] == m.gp_carrier[:, 1])
        area_at_wheel = np.zeros(self._n_arms)
        if pressed.any():
            np.add.at(area_at_wheel, m.gp_carrier[pressed, 0], m.gp_area[pressed])
            p_static = self._vehicle_mass * GRAVITY / float(np.sum(m.gp_area[pressed]))
        else:  # a rigid chord: each point's area on its wheels in their shares squared
            run = m.gp_via_belt
            for e in range(2):
                np.add.at(area_at_wheel, m.gp_carrier[run, e],
                          m.gp_weight[run, e] ** 2 * m.gp_area[run])
            p_static = self._vehicle_mass * GRAVITY / float(np.sum(m.gp_area[run]))
        area = float(np.max(area_at_wheel))
        k_contact = 0.0
        for soil in soils:
            if soil.law == "firm":
                k = soil.firm_stiffness
            else:
                kb = soil.k_c / m.track_width + soil.k_phi
                z = (p_static / kb) ** (1.0 / soil.n)
                k = soil.n * p_static / z
            k_contact = max(k_contact, k * area)
        k_bump = float(np.max(m.jounce_stiffness / lever**2))
        return math.sqrt(max(k_contact, k_bump) / m_wheel)

    def default_step(self, soils: list[SoilParameters]) -> float:
        """Default internal step [s], derived from the data (see ``superelement.toml``)."""
        return min(self.params.max_internal_step,
                   self.params.step_times_frequency / self._fastest_mode(soils))

    def _point_boxes(self) -> np.ndarray:
        """float64[n_tracks, 4]: per track, the half sides (x, y, z) of the hull-fixed box
        of its ground points and their furthest distance from the hull centre [m], at the
        arms' rest angles (their travel is within :data:`RAY_REACH`)."""
        local = self._ground_point_positions(np.zeros(self._n_arms))
        side = self._model.gp_side
        boxes = np.zeros((N_SIDES, 4))
        for s in range(N_SIDES):
            pts = local[side == s]
            boxes[s, :3] = 0.5 * (pts.max(axis=0) - pts.min(axis=0))
            boxes[s, 3] = np.max(np.linalg.norm(pts, axis=1))
        return boxes

    def _initial_state(self, position: tuple[float, float], yaw: float) -> np.ndarray:
        x = np.zeros(K.state_size(self._model.gp_side.shape[0], self._n_arms))
        x[K.X_Q:K.X_Q + 4] = (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))
        x[K.X_R:K.X_R + 2] = position
        # Height: the lowest ground point just touches the ground.
        rot = rotation_matrix(x[K.X_Q:K.X_Q + 4])
        pts = self._ground_point_positions(np.zeros(self._n_arms))
        world = pts @ rot.T + np.array([position[0], position[1], 0.0])
        ground = self.terrain.height(world[:, 0], world[:, 1])
        x[K.X_R + 2] = float(np.max(ground - world[:, 2]))
        return x

    def start_rolling(self, speed: float) -> None:
        """Set the vehicle rolling rigidly forward at ``speed`` [m/s] from its current pose."""
        x = self._x
        rot = rotation_matrix(x[K.X_Q:K.X_Q + 4])
        x[K.X_V:K.X_V + 3] = speed * rot[:, 0]
        psid = K.x_psid(self._n_arms)
        x[psid:psid + 2] = speed / self._model.pitch_radius
        x[K.x_shear(self._n_arms):] = 0.0  # rolling freely: the friction held at rest is let go

    # ------------------------------------------------------------------ settling
    def settle(self, criterion: SettleCriterion | None = None) -> SettleReport:
        """Relax to static equilibrium with the shared criterion (:func:`..settling.settle`)."""
        self.settle_report = settle(self, criterion, GRAVITY)
        return self.settle_report

    def relax(self, duration: float, brake_torque: float) -> None:
        """Integrate ``duration`` [s] braked at ``brake_torque`` [N·m] with the settling
        damping :data:`RELAX_RATE`; the held inputs are untouched."""
        brakes = np.zeros(len(INPUT_NAMES))
        brakes[INPUT_NAMES.index("brake_torque_left")] = brake_torque
        brakes[INPUT_NAMES.index("brake_torque_right")] = brake_torque
        n = max(1, round(duration / self.internal_step))
        self._advance(n, duration / n, brakes, RELAX_RATE)

    def end_settle(self) -> None:
        """Start from the settled pose at rest; the pads' shear displacements stay (on firm
        ground they hold the settled friction forces)."""
        x = self._x
        x[K.X_V:K.X_V + 3] = 0.0
        x[K.X_W:K.X_W + 3] = 0.0
        n = self._n_arms
        x[K.x_thd(n):K.x_thd(n) + n] = 0.0
        x[K.x_psid(n):K.x_psid(n) + 2] = 0.0
        self._time = 0.0

    def kinetic_energy(self) -> float:
        """Kinetic energy of the hull, the arms and the track drives [J]."""
        x = self._x
        v = x[K.X_V:K.X_V + 3]
        w = x[K.X_W:K.X_W + 3]
        m = self._model
        ke = 0.5 * m.mass * v @ v + 0.5 * w @ (m.inertia * w)
        n = self._n_arms
        ke += 0.5 * np.sum(m.arm_mass * 0.1 * x[K.x_thd(n):K.x_thd(n) + n] ** 2)
        ke += 0.5 * np.sum(m.drive_inertia * x[K.x_psid(n):K.x_psid(n) + 2] ** 2)
        return float(ke)

    def ground_moment_about_com(self) -> np.ndarray:
        """Moment of the ground reaction (last internal step) about the vehicle's mass
        centre (hull and arms), world [N·m]."""
        x = self._x
        rot = rotation_matrix(x[K.X_Q:K.X_Q + 4])
        m = self._model
        arms = m.arm_pivot + m.arm_com
        arm_mass = m.arm_mass
        # arm mass centres at θ = 0 (an arm turns by a few hundredths of a radian)
        shift = rot @ ((arm_mass[:, None] * arms).sum(0) / (m.mass + arm_mass.sum()))
        d = self._diag
        gf, gm = K.d_ground_force(self._n_arms), K.d_ground_moment(self._n_arms)
        force = d[gf:gf + 3]
        return d[gm:gm + 3] - np.cross(shift, force)

    def _advance(self, n: int, h: float, inputs: np.ndarray, relax: float = 0.0,
                 outputs: bool = False) -> None:
        """``n`` internal steps of ``h`` [s] of the state, in one compiled call
        (:func:`.stepping.step_held`: the tile reservation, the steps, the pool's overflow
        check and, with ``outputs``, the output vector ``_out``)."""
        if self.memory is not None and self.memory.field is not self._ground.field:
            self._use_field()
        status, value = step_held(self._step_pack, inputs, n, h, relax, outputs, True)
        if status == GROW:  # the pool grows first (Python), then the step
            self.memory.keep_free(value)
            self._use_field()
            status, value = step_held(self._step_pack, inputs, n, h, relax, outputs, False)
        if status == DIVERGED:
            raise StepError(self._time + value * h,
                            "super-element state became non-finite (diverged)")
        if status == OVERFLOWED:
            # a write found the pool full: that soil's rut and depth were lost
            raise StepError(self._time + n * h,
                            f"the ground memory ran out of free tiles within one step (pool "
                            f"of {self.memory.field.coords.shape[0]} tiles, budget "
                            f"{self.memory.settings.max_tiles}): more new ground than the "
                            f"pool margin; use a shorter communication step or a larger "
                            f"ground-memory budget")

    def _hold_step(self) -> None:
        """Hold what :func:`.stepping.step_held` reads (:class:`.stepping.StepPack`): once,
        and again whenever the ground memory's field is replaced (:meth:`_use_field`)."""
        memory = self.memory
        if memory is None:
            boxes, reach, tile, margin = np.zeros((N_SIDES, 4)), 0.0, 1.0, 0
            self._rut_rear_x = np.zeros(N_SIDES)
        else:  # the reservation (every tile a write in the next step can create: a write
            # is a stripe across the belt, half its width, covers the cells whose centres lie
            # in it, one cell, and a point's ray may meet the ground off the point on a
            # slope, RAY_REACH; .reservation.tiles_to_keep_free), the rut outputs' rear hubs
            if self._boxes is None:
                self._boxes = self._point_boxes()
            self._rear_hub_x()
            boxes = self._boxes
            reach = 0.5 * self._model.track_width + memory.cell + RAY_REACH
            tile = TILE * memory.cell
            margin = memory.settings.margin
        self._step_pack = hold_pack(StepPack(
            self._x, self._diag, self._out, *self._packed, self._field_fields,
            memory is not None, boxes, float(reach), float(tile), int(margin),
            float(self._model.pitch_radius), self._hull_offset, self._track_centre_y,
            float(SLIP_SPEED_FLOOR), int(self._n_arms), self._rut_rear_x,
            float(self.data.track.width), float(RUT_GAP), float(RUT_BAND),
            float(RUT_WIDTH_SHARE), self._rut_depth_slots, self._rut_profile_starts,
            int(RUT_PROFILE_STATIONS)))

    # ------------------------------------------------------------------ public API
    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self._time

    @property
    def vehicle_mass(self) -> float:
        """Total mass as built from the data file [kg]."""
        return self._vehicle_mass

    def step(self, dt: float, inputs: Mapping[str, float]) -> dict[str, float]:
        """Advance by ``dt`` [s]; return every output port.

        Parameters
        ----------
        dt : float
            Communication step [s], > 0. Split into equal internal steps no longer than
            ``internal_step``.
        inputs : mapping
            Values of the input ports (:data:`~fmus.tracked_vehicle.ports.INPUT_NAMES`); a
            missing one keeps its last value (:class:`~..inputs.InputHold`).
        """
        self._advance_by(dt, inputs)
        return self._output_dict()

    def step_values(self, dt: float, inputs: Mapping[str, float]) -> np.ndarray:
        """:meth:`step`, the outputs as one vector in ``output_names`` order (a new array;
        the same values as the dict, tested): for a host that keeps them as a vector."""
        self._advance_by(dt, inputs)
        return self._out.copy()

    def outputs(self) -> dict[str, float]:
        """Current values of every output port (SI units, see ``ports.py``)."""
        self._kernel_outputs()
        if self._constant_outputs is None:
            self._write_rut(self._out)
        return self._output_dict()

    def _output_dict(self) -> dict[str, float]:
        """``_out`` as the dict of every output port."""
        if self._constant_outputs is not None:  # the model's ports hold constants: the
            out = self._constant_outputs.copy()  # kernel's written on a copy of them
            n = len(self._kernel_names)
            out.update(zip(self._kernel_names, self._out[:n].tolist(), strict=True))
            return out
        return dict(zip(self.output_names, self._out.tolist(), strict=True))

    def _advance_by(self, dt: float, inputs: Mapping[str, float]) -> None:
        """Advance by ``dt`` [s] in equal internal steps no longer than ``internal_step``;
        the output vector ``_out`` of the step's end written."""
        check_step(dt, self._time)
        values = self._hold.update(inputs, self._time)
        n = max(1, math.ceil(dt / self.internal_step - 1e-9))
        self._advance(n, dt / n, values, 0.0, True)
        self._time += dt

    def _kernel_outputs(self) -> None:
        """The kernel's output ports into ``self._out``, from the state and diagnostics."""
        K.output_values(self._x, self._diag, self._model.pitch_radius, self._hull_offset,
                        self._track_centre_y, SLIP_SPEED_FLOOR, self._out, self._n_arms)

    def _model_ports_constant(self) -> dict[str, float] | None:
        """Every output port with the model's own (:data:`~.kernel.MODEL_OUTPUTS`) filled,
        when those are constants (the mass, and no rut with the per-contact ground) and
        follow the kernel's ports in ``output_names`` (None otherwise): a copy of it with the
        kernel's values written in is a third the work of a new dict of all 72 ports."""
        n_kernel = len(self.output_names) - len(K.MODEL_OUTPUTS)
        self._kernel_names = self.output_names[:n_kernel]
        if self.memory is not None or self.output_names[n_kernel:] != K.MODEL_OUTPUTS:
            return None
        self._write_rut(self._out)
        return dict(zip(self.output_names, self._out.tolist(), strict=True))

    def _write_rut(self, out: np.ndarray) -> None:
        """``rut_depth_*`` and ``rut_profile_*`` [m] into the output vector ``out``, behind
        each track's rear hub (0 with the paper's per-contact ground, which keeps no rut)."""
        slots = self._rut_slots
        if self.memory is None:
            for side in range(2):
                out[slots.depth[side]] = 0.0
                out[slots.profile[side]] = 0.0
            return
        self._use_field()
        K.rut_outputs(self._x, self._field_fields, self._rear_hub_x(), self._track_centre_y,
                      self.data.track.width, RUT_GAP, RUT_BAND, RUT_WIDTH_SHARE, out,
                      self._rut_depth_slots, self._rut_profile_starts, RUT_PROFILE_STATIONS)

    def _rear_hub_x(self) -> np.ndarray:
        """Per side, the x of the rear hub (sprocket or idler) in the hull frame [m], behind
        which the rut outputs are read."""
        if self._rut_rear_x is None:
            self._rut_rear_x = np.array([np.min(self._model.hubs[s, :, 0]) for s in range(2)])
        return self._rut_rear_x

    def _use_field(self) -> None:
        """Follow the ground memory's arrays when they were replaced (the pool grew, a state
        was restored): the compiled calls read them from ``_field_fields``."""
        field = self.memory.field
        if field is not self._ground.field:
            self._ground = self._ground._replace(field=field)
            self._field_fields = tuple(field)
            self._hold_step()

    def get_state(self) -> StateImage:
        """A deep copy of the complete state: ``x`` (kernel layout ``kernel.X_*``),
        ``diagnostics`` (``kernel.D_*``, of the last internal step, and the state kept in
        them: the strings' path lengthening, the run's ground force, the laid links) and the
        held ``inputs``."""
        arrays = {"x": self._x, "diagnostics": self._diag, "inputs": self._hold.values}
        if self.memory is not None:  # the ground memory, as its exact bytes
            arrays["ground"] = np.frombuffer(self.memory.to_bytes(), dtype=np.uint8)
        return StateImage(self.fidelity, self._time, arrays).copy()

    def set_state(self, state: StateImage) -> None:
        """Restore a state from :meth:`get_state` (continues bit-identically)."""
        try:
            state.check(self.fidelity, {"x": self._x.shape, "diagnostics": self._diag.shape,
                                        "inputs": self._hold.values.shape})
        except ValueError as exc:
            raise ParameterError("Vehicle.set_state", "state", str(exc)) from None
        if ("ground" in state.arrays) != (self.memory is not None):
            raise ParameterError("Vehicle.set_state", "state",
                                 "state image of a vehicle with another shear_memory setting")
        if self.memory is not None:
            self.memory = GroundMemory.from_bytes(state.arrays["ground"].tobytes(),
                                                  where="state image")
            self._use_field()
        self._x[:] = state.arrays["x"]
        self._diag[:] = state.arrays["diagnostics"]
        self._hold.values[:] = state.arrays["inputs"]
        self._time = float(state.time)

    def set_chassis_velocity(self, linear: np.ndarray, angular: np.ndarray) -> None:
        """Give the lumped hull a rigid motion: mass-centre velocity ``linear`` [m/s] and
        angular velocity ``angular`` [rad/s], both world frame (release tests)."""
        x = self._x
        rot = rotation_matrix(x[K.X_Q:K.X_Q + 4])
        x[K.X_V:K.X_V + 3] = np.asarray(linear, dtype=float)
        x[K.X_W:K.X_W + 3] = rot.T @ np.asarray(angular, dtype=float)

    def body_poses(self) -> BodyPoses:
        """Display poses: the hull, arms, wheels, sprockets and idlers, and links placed
        along the belt path (:mod:`.display`); no per-link pressure or pin force (NaN)."""
        x = self._x
        return display_poses(self._display, x[K.X_R:K.X_R + 3], x[K.X_Q:K.X_Q + 4],
                             x[K.X_TH:K.X_TH + self._n_arms],
                             x[K.x_psi(self._n_arms):K.x_psi(self._n_arms) + 2],
                             self._track_centre_y, self._time)

    def ground_vertical_force(self) -> float:
        """Sum of the world-vertical ground forces of the last internal step [N]."""
        return float(self._diag[K.d_normal_sum(self._n_arms)])

    def diagnostics(self) -> dict[str, float]:
        """:data:`~..vehicle.DIAGNOSTIC_KEYS` and those of the class docstring."""
        d = self._diag
        n = self._n_arms
        tr, comp = K.d_traction(n), K.d_compaction(n)
        return {"kinetic_energy": self.kinetic_energy(),
                "ground_vertical_force": float(d[K.d_normal_sum(n)]),
                "weight": self._vehicle_mass * GRAVITY,
                "max_sinkage": float(d[K.d_penetration_max(n)]),
                "internal_step": self.internal_step, "critical_step": self.critical_step,
                "traction_left": float(d[tr]),
                "traction_right": float(d[tr + 1]),
                "compaction_resistance": float(d[comp] + d[comp + 1]),
                **self.roller_loads()}

    def roller_loads(self) -> dict[str, float]:
        """``roller_load_<side>_<k>`` [N] (k = 1 front): the belt's wrap force on each
        support roller in the last step plus the top-run weight over its share of the span
        (see the class docstring); none without rollers."""
        n_r = self.data.n_rollers
        start = K.d_roller_load(self._n_arms)
        belt = self._diag[start:start + N_SIDES * n_r]
        rot = rotation_matrix(self._x[K.X_Q:K.X_Q + 4])
        loads = belt + self._roller_weight * max(rot[2, 2], 0.0)
        order = [sorted(range(n_r * s, n_r * (s + 1)),
                        key=lambda r: -self._model.roller_hubs[r, 0]) for s in range(N_SIDES)]
        return {f"roller_load_{side}_{k + 1}": float(loads[order[s][k]])
                for s, side in enumerate(("left", "right")) for k in range(n_r)}


def _firm_ground_as_janosi(table: np.ndarray, pad_shear: float) -> np.ndarray:
    """Firm-ground rows rewritten as the same penalty pressure with Janosi friction.

    The firm law's friction is a Coulomb law regularised as a viscous one below a slip speed.
    On a link of the detailed model that damper sits in series with the link's compliance
    (pins, wheel contact); the super-element has no such compliance between the ground and
    the wheels, so the damper alone would hold a braked hull like a dashpot (the pitch mode
    came out critically damped). Here the friction builds up elastically over the pads' shear
    displacement instead: p = k δ + c δ̇ is Bekker's law with n = 1, k_φ = k, C = c, and the
    friction is Janosi's with c = 0, tan φ = μ, K = K_L = ``pad_shear`` [m].
    """
    out = table.copy()
    firm = out[:, F_LAW] == LAW_FIRM
    out[firm, F_LAW] = LAW_BEKKER
    out[firm, F_N] = 1.0
    out[firm, F_K_C] = 0.0
    out[firm, F_K_PHI] = table[firm, F_FIRM_STIFFNESS]
    out[firm, F_DAMPING] = table[firm, F_FIRM_DAMPING]
    out[firm, F_COHESION] = 0.0
    out[firm, F_TAN_PHI] = table[firm, F_FIRM_MU]
    out[firm, F_K_SHEAR] = pad_shear
    out[firm, F_K_LATERAL] = pad_shear
    out[firm, F_TOE_STIFFNESS] = 0.0
    return out


def _wheel_centres(pivot: np.ndarray, wheel: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Chassis-frame wheel centres of the arms at arm angles ``theta`` [rad], from their
    ``pivot`` and pivot-to-wheel vector ``wheel`` at θ = 0 (n, 3) [m]."""
    c, sn = np.cos(theta), np.sin(theta)
    turned = np.stack([c * wheel[:, 0] + sn * wheel[:, 2], wheel[:, 1],
                       -sn * wheel[:, 0] + c * wheel[:, 2]], axis=1)
    return pivot + turned


def _parallel(d: np.ndarray) -> np.ndarray:
    """Diagonal of the parallel-axis term d·d I − d dᵀ (per unit mass)."""
    return np.array([d[1] ** 2 + d[2] ** 2, d[0] ** 2 + d[2] ** 2, d[0] ** 2 + d[1] ** 2])


def create_superelement(options: VehicleOptions,
                        parameters_file: str | Path = SUPERELEMENT_DATA) -> SuperelementVehicle:
    """Build a super-element vehicle from :class:`~..options.VehicleOptions` (see there).

    Parameters
    ----------
    options : VehicleOptions
        What builds the vehicle; settled at rest first, then set rolling at the initial speed.
    parameters_file : str or Path
        Super-element parameter file.
    """
    o = options
    data = load_vehicle(o.vehicle_file or None)
    terrain = flat() if o.terrain is None else o.terrain
    base = o.soil if isinstance(o.soil, SoilParameters) else load_soil(o.soil)
    soils = [base] + [base if n is None else load_soil(n) for n in terrain.soil_names[1:]]
    return SuperelementVehicle(data, terrain, soils, load_superelement_parameters(parameters_file),
                               o)
