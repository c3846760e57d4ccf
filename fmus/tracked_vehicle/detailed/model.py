"""The detailed (link-by-link) fidelity of the :class:`~..vehicle.Vehicle` face.

``create_detailed`` loads the vehicle data, soil and terrain, assembles the bodies with both
tracks wrapped, builds the compiled force model and (by default) settles it to static
equilibrium with the shared criterion of :mod:`..settling`.
``DetailedVehicle.step(dt, inputs)`` advances by one communication step — all internal
sub-steps in one compiled call — and returns every output port of :mod:`..ports`.

The internal step: the stability bound ``h_crit`` of the semi-implicit Euler scheme follows
from the data (:mod:`.dynamics.stability`); the default internal step is ``0.8·h_crit`` (the
bound is conservative: Gershgorin row sums with every link contact point engaged); a user
step at or above ``h_crit`` is refused with the reason. A communication step ``dt`` is split
into ``ceil(dt / internal_step)`` equal sub-steps.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from operator import is_not

import numpy as np

from ..assembly import AssemblyReport, assemble
from ..bodies import BodyArrays, BodyIndex
from ..conventions import GRAVITY, rotation_matrix
from ..errors import ParameterError, StepError
from ..holder import hold
from ..inputs import InputHold, check_step
from ..options import VehicleOptions
from ..ports import INPUT_NAMES, output_names, rut_slots
from ..poses import BodyPoses
from ..settling import SettleCriterion, SettleReport, settle
from ..soil import SoilParameters, load_soil, soil_table
from ..soil.link_force import N_SOIL_STATE, S_J_LAT, S_J_LONG
from ..soil.parameters import F_LAW, LAW_FIRM
from ..state_image import StateImage
from ..terrain import Terrain, flat
from ..terrain.ground_memory import GroundMemory, start_memory
from ..terrain.rut_outputs import RUT_BAND, RUT_GAP, RUT_PROFILE_STATIONS, RUT_WIDTH_SHARE
from ..vehicle_data import VehicleData, load_vehicle
from .dynamics import system
from .dynamics.ground import make_ground
from .dynamics.kinematics import element_coordinates
from .dynamics.stability import StepLimit, step_limit
from .dynamics.system import (
    ForceModel,
    PackedSystem,
    advance_packed,
    energy,
    make_work,
    pack_system,
)
from .dynamics.vehicle_elements import (
    ElementMap,
    build_force_model,
    with_brake_regularisation,
    with_friction_regularisation,
)
from .outputs import (
    OutputGeometry,
    chassis_yaw,
    missing_tiles_packed,
    output_layout,
    output_vector,
    rut_into,
    step_outputs,
    step_outputs_pack,
)
from .track_loads import track_loads
from .user_elements import evaluate, instantiate

#: default internal step as a fraction of the stability bound. The bound is conservative:
#: measured on the M113 (LETE sand and asphalt, 5 m/s, 1 s with a torque step) the model is
#: stable up to ~2.4x the bound (all 10 link contact points counted as engaged). Counting
#: the ~6 points really engaged (+36 % step) rings the soil kernel's firm-ground friction
#: (asphalt), which is itself at its explicit limit; see the issue report.
STEP_SAFETY = 0.8
#: the soil wrench is evaluated every SOIL_SUBSTEPS internal steps and held in between
#: (Bekker-type soils only). Measured: the soil kernel is ~45-55 % of an internal step; a
#: LETE-sand link (~1e6 N/m normal, ~4e4 N/m Janosi shear) has h·ω ≈ 0.03 per step, so a
#: 2-step hold samples a ≤ 40 Hz mode at 4 kHz. Firm ground is evaluated every step: its
#: regularised Coulomb friction acts as a damper μ·p·A/v_ε that is already at the explicit
#: stability limit per step (see the report), a hold would double it.
SOIL_SUBSTEPS = 2
#: sampling interval of user force elements [s] (held between samples, see _advance)
USER_ELEMENT_INTERVAL = 1.0e-3
#: artificial damping rate while settling [1/s]. Measured (M113 on asphalt): c = 3 1/s settles
#: the pitch moment in ~0.6 s; c = 10-20 1/s over-damps the 0.8 Hz pitch mode into a creep of
#: seconds, and zeroing velocities at kinetic-energy peaks (kinetic damping) was slower too.
RELAX_RATE = 3.0


class DetailedVehicle:
    """The detailed vehicle: state, compiled force model, stepping and outputs.

    Implements :class:`~..vehicle.Vehicle`; build it with :func:`create_detailed` (or
    ``create_vehicle``). Attributes ``time`` [s] and ``internal_step`` [s] are public;
    ``settle_report`` and ``assembly_report`` say how the start state was made.

    Diagnostics beside :data:`~..vehicle.DIAGNOSTIC_KEYS`: ``potential_energy`` (gravity),
    ``elastic_energy``, ``total_energy`` [J]; ``work_in`` (drive torques + drawbar since
    t = 0) and ``brake_dissipation`` [J]; ``max_pin_stretch``, ``max_hub_offset``,
    ``max_penetration`` [m] (maxima over the last step); ``roller_load_<side>_<k>`` [N] on
    each support roller (mean over the last step); ``track_on_road_wheels``,
    ``track_on_rollers``, ``track_on_sprockets``, ``track_on_idlers`` [N], the world-vertical
    force of the track on those bodies (both sides, current state), and ``track_weight`` [N]:
    at rest they sum to the weight (:mod:`.track_loads`).
    """

    fidelity = "detailed"

    def __init__(self, data: VehicleData, terrain: Terrain, soil: SoilParameters,
                 bodies: BodyArrays, index: BodyIndex, assembly_report: AssemblyReport,
                 internal_step: float | None,
                 pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 memory: GroundMemory | None = None) -> None:
        self.data = data
        #: output ports of this vehicle (the wheel loads follow its station count)
        self.output_names: tuple[str, ...] = output_names(data.n_wheels)
        self._rut_slots = rut_slots(self.output_names)
        self._pose = pose  # (x, y, yaw) of the assembly, for start_rolling
        self.terrain = terrain
        self.soil = soil
        self.index = index
        self.assembly_report = assembly_report
        self.gravity = GRAVITY
        self.bodies = bodies
        self.vehicle_mass = float(np.sum(bodies.mass))
        model, emap = build_force_model(data, index, bodies, GRAVITY)
        self.element_map: ElementMap = emap
        self.user_elements: dict[str, object] = {}
        model = self._attach_user_elements(model)
        self.fixed = np.zeros(index.n_bodies, dtype=np.bool_)
        self.limit: StepLimit = step_limit(model, bodies.mass, bodies.inertia)
        h_default = STEP_SAFETY * self.limit.h_critical
        if internal_step is None:
            h = h_default
        else:
            h = float(internal_step)
            if not (math.isfinite(h) and h > 0.0):
                raise ParameterError("create_vehicle", "internal_step",
                                     f"must be a finite time > 0 s, got {internal_step}")
            if h >= self.limit.h_critical:
                raise ParameterError(
                    "create_vehicle", "internal_step",
                    f"{h:.3g} s is unstable: the explicit integrator needs h < "
                    f"{self.limit.h_critical:.3g} s (fastest mode {self.limit.omega_max:.0f} "
                    f"rad/s, {self.limit.what} of body {self.limit.body}, damping rate "
                    f"{self.limit.gamma_max:.0f} 1/s; h²ω² + 2hγ < 4). Default: "
                    f"{h_default:.3g} s")
        self.internal_step = h
        j_s = float(bodies.inertia[index.sprockets[0], 1])
        model = with_brake_regularisation(model, j_s, h_default)
        # both regularisations use the default step, so the model does not change with the
        # user's internal step (a smaller step is only more stable with them)
        self.model: ForceModel = with_friction_regularisation(
            model, h_default, data.track.link_mass, j_s, data.geometry.pitch_radius)
        # soil per terrain patch index: 0 = the scenario soil
        soils = [soil] + [load_soil(n) for n in terrain.soil_names[1:]]
        g = data.geometry
        links = np.arange(index.links[0].start, index.links[1].stop, dtype=np.int64)
        table = soil_table(soils)
        if memory is not None and memory.n_tiles == 0 and np.all(table[:, F_LAW] == LAW_FIRM):
            memory = None  # firm ground does not deform: nothing to remember
        self.memory = memory
        n_sub = g.link_sub_offsets.shape[0]
        self.ground = make_ground(links, g.link_sub_offsets, g.link_sub_area,
                                  data.track.width, table, terrain, N_SOIL_STATE, memory,
                                  (0.5 * data.track.pitch / n_sub, 0.5 * data.track.width))
        self.soil_every = 1 if np.any(table[:, F_LAW] == LAW_FIRM) else SOIL_SUBSTEPS
        self.work = make_work(index.n_bodies, self.model)
        self.brake_z = np.zeros(2)
        self.work_total = np.zeros(2)
        self.rs_extra = np.zeros(self.model.rs_body.shape[0])
        self.ts_extra = np.zeros(self.model.ts_body.shape[0])
        self.time = 0.0
        self._hold = InputHold()
        self._inputs = np.zeros(len(INPUT_NAMES))
        ac = rotation_matrix(bodies.q[index.chassis])
        rel = lambda row: ac.T @ (bodies.r[row] - bodies.r[index.chassis])  # noqa: E731
        self.out_geo = OutputGeometry(
            pitch_radius=g.pitch_radius, chain_radius=g.chain_radius,
            track_y=np.array([rel(index.sprockets[s])[1] for s in range(2)]),
            sprocket_x=float(rel(index.sprockets[0])[0]),
            idler_x=float(rel(index.idlers[0])[0]),
            total_mass=self.vehicle_mass)
        self._layout = output_layout(self.output_names, index, self.out_geo,
                                     emap.pins, emap.road_wheels)
        slots = self._rut_slots
        # the step's outputs in one compiled call (step_values): the layout held once
        pack = step_outputs_pack(
            self._layout, index.chassis, memory is not None,
            (*slots.depth, slots.profile[0].start, slots.profile[1].start,
             RUT_PROFILE_STATIONS),
            (min(self.out_geo.idler_x, self.out_geo.sprocket_x), *self.out_geo.track_y,
             data.track.width, RUT_GAP, RUT_BAND, RUT_WIDTH_SHARE))
        self._out_pack = pack  # its r0: the chassis position at the step's start (step writes)
        self._step_out = hold(pack)
        self.settle_report = None
        self._packed: tuple[tuple, PackedSystem] | None = None
        self._link_reach: float | None = None
        self._last = np.zeros(len(self.output_names))
        self._last_diag = np.zeros(system.N_DIAG)
        self._refresh_outputs()

    # ------------------------------------------------------------------ user elements
    def _attach_user_elements(self, m: ForceModel) -> ForceModel:
        d = self.data
        emap = self.element_map
        tb_rows = emap.torsion_bars.ravel()
        # a user torsion bar replaces the built-in one on its stations only
        bar_rows = emap.torsion_bars[:, [st - 1 for st in d.torsion_bar.element_stations]
                                     ].ravel()
        damp_rows = emap.dampers[emap.dampers >= 0]
        rs_k, rs_t0, rs_c = m.rs_k.copy(), m.rs_t0.copy(), m.rs_c.copy()
        rs_table, rs_klo, rs_khi = m.rs_table.copy(), m.rs_klo.copy(), m.rs_khi.copy()
        rs_cstop = m.rs_cstop.copy()
        ts_k, ts_f0, ts_c, ts_table = m.ts_k.copy(), m.ts_f0.copy(), m.ts_c.copy(), \
            m.ts_table.copy()
        for section, spec, rows in (("torsion_bar", d.torsion_bar.element, bar_rows),
                                    ("bump_stops", d.bump_stops.element, tb_rows),
                                    ("dampers", d.dampers.element, damp_rows),
                                    ("tensioner", d.tensioner.element, emap.tensioners)):
            if spec is None:
                continue
            self.user_elements[section] = (instantiate(section, spec.target, spec.parameters,
                                                       len(rows)), rows)
            if section == "torsion_bar":
                rs_k[rows] = 0.0
                rs_t0[rows] = 0.0
                rs_c[rows] = 0.0
                rs_table[rows] = -1
            elif section == "bump_stops":
                rs_klo[rows] = 0.0
                rs_khi[rows] = 0.0
                rs_cstop[rows] = 0.0
            else:
                ts_k[rows] = 0.0
                ts_f0[rows] = 0.0
                ts_c[rows] = 0.0
                ts_table[rows] = -1
        return m._replace(rs_k=rs_k, rs_t0=rs_t0, rs_c=rs_c, rs_table=rs_table, rs_klo=rs_klo,
                          rs_khi=rs_khi, rs_cstop=rs_cstop, ts_k=ts_k, ts_f0=ts_f0, ts_c=ts_c,
                          ts_table=ts_table)

    def _user_loads(self, h: float) -> None:
        b = self.bodies
        element_coordinates(self.model, b.r, b.q, b.v, b.w, self.work)
        self.rs_extra[:] = 0.0
        self.ts_extra[:] = 0.0
        for section, (el, rows) in self.user_elements.items():
            if section in ("torsion_bar", "bump_stops"):
                x, xd, target = self.work.rs_angle[rows], self.work.rs_rate[rows], self.rs_extra
            else:
                x, xd, target = self.work.ts_len[rows], self.work.ts_rate[rows], self.ts_extra
            target[rows] += evaluate(section, el, x.copy(), xd.copy(), h, self.time)

    # ------------------------------------------------------------------ stepping
    def _memory_ready(self, span: float) -> None:
        """Keep free, in the ground memory, every tile the links can write in the next
        ``span`` [s]: per track, the box of its links grown by a link's half diagonal and its
        ground-face height (a sub-area's footprint lies within its link, however the link is
        tilted), one cell (a write covers the cells whose centres lie in it) and the ground
        the track can reach in ``span`` (hull speed, and its rotation at the furthest
        link). The first step after settling lays the whole settled footprint, which a fixed
        margin of tiles did not hold at finer cells."""
        if self.memory is None:
            return
        b, ch = self.bodies, self.index.chassis
        v, w = b.v[ch], b.w[ch]
        if self._link_reach is None:  # the links' furthest distance from the hull centre
            self._link_reach = float(np.max(np.linalg.norm(
                b.r[self.index.links[0].start:self.index.links[1].stop] - b.r[ch], axis=1)))
        track = self.data.track
        grow = (0.5 * math.hypot(track.pitch, track.width) + abs(track.ground_face_height)
                + self.memory.cell + span * (math.hypot(v[0], v[1]) + self._link_reach
                                             * math.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2)))
        # GroundMemory.ensure_room_near in one compiled call on the packed system (its field
        # is the memory's: the packed system is rebuilt whenever the ground is replaced)
        if self.memory.keep_free(int(missing_tiles_packed(self._packed_system(),
                                                          self._step_out, grow))):
            self.ground = self.ground._replace(field=self.memory.field)

    def _run(self, n: int, h: float, relax: float) -> None:
        self._memory_ready(n * h)
        st, k = advance_packed(self._packed_system(), n, h, relax, self.soil_every)
        if st != system.OK:
            raise StepError(self.time + (k + 1) * h, system.STATUS_TEXT[st])
        if self.memory is not None and self.memory.overflowed():
            raise StepError(self.time + n * h, "the ground memory ran out of free tiles "
                            "within one step (more new ground than the pool margin); use a "
                            "shorter communication step")

    def _packed_system(self) -> PackedSystem:
        """The arrays of the compiled step in one structure (:func:`.dynamics.system.
        pack_system`), built again when one of them was rebound (a new ground or model)."""
        b = self.bodies
        parts = (b.r, b.q, b.v, b.w, b.mass, b.inertia, self.fixed, self.model, self.ground,
                 self.work, self._inputs, self.rs_extra, self.ts_extra, self.brake_z)
        packed = self._packed
        # the structure holds the objects, so an unchanged identity is an unchanged object
        if packed is None or any(map(is_not, parts, packed[0])):
            packed = self._packed = (parts, pack_system(*parts))
        return packed[1]

    def _advance(self, dt: float, inputs: np.ndarray, relax: float = 0.0) -> None:
        """Integrate ``dt`` [s] with constant inputs (port order; no output bookkeeping)."""
        self._inputs[:] = inputs
        n = max(1, math.ceil(dt / self.internal_step - 1e-9))
        h = dt / n
        if not self.user_elements:
            self._run(n, h, relax)
        else:
            # user elements are sampled every USER_ELEMENT_INTERVAL and held in between:
            # their modes (suspension, ~1 Hz; stops, ~15 Hz) are slow against that rate
            wk = self.work
            per = max(1, min(n, math.floor(USER_ELEMENT_INTERVAL / h + 1e-9)))
            accs = (wk.bu_acc, wk.wh_acc, wk.sp_acc, wk.spin_acc, self.ground.acc_force,
                    self.ground.acc_pressure)
            sums = [np.zeros_like(a) for a in accs]
            diag = np.zeros_like(wk.diag)
            done = 0
            while done < n:
                k = min(per, n - done)
                self._user_loads(k * h)
                self._run(k, h, relax)
                for s, a in zip(sums, accs, strict=True):
                    s += k * a
                diag[:3] = np.maximum(diag[:3], wk.diag[:3])
                diag[3:] += wk.diag[3:]
                done += k
            for s, a in zip(sums, accs, strict=True):
                a[:] = s / n
            wk.diag[:] = diag
        self.work_total += self.work.diag[system.DIAG_WORK_IN:system.DIAG_BRAKE_WORK + 1]

    def step(self, dt: float, inputs: Mapping[str, float]) -> dict[str, float]:
        """Advance one communication step.

        Parameters
        ----------
        dt : float
            Step [s], > 0.
        inputs : Mapping[str, float]
            Values for :data:`..ports.INPUT_NAMES`; a missing one keeps its last value
            (:class:`~..vehicle.InputHold`).

        Returns
        -------
        dict[str, float]
            Every output port value (``self.output_names``) at the end of the step.

        Raises
        ------
        StepError
            Non-finite input or dt, or divergence (naming the time and the cause).
        """
        return dict(zip(self.output_names, self.step_values(dt, inputs).tolist(), strict=True))

    def step_values(self, dt: float, inputs: Mapping[str, float]) -> np.ndarray:
        """:meth:`step`, the outputs as one vector in ``output_names`` order: for a host that
        keeps them as a vector (the model keeps the array as its last outputs: do not modify
        it)."""
        check_step(dt, self.time)
        values = self._hold.update(inputs, self.time)
        b = self.bodies
        c = self.index.chassis
        vz0 = float(b.v[c, 2])
        self._out_pack.r0[:] = b.r[c]  # the step means' start
        yaw0 = chassis_yaw(b.q, c)
        self._advance(dt, values)
        self.time += dt
        # every output of the step, the step means and the rut, in one compiled call
        vals = np.zeros(len(self.output_names))
        if not step_outputs(self._packed_system(), self._step_out, vz0, dt, yaw0, vals):
            bad = [k for k, x in zip(self.output_names, vals, strict=True) if not math.isfinite(x)]
            raise StepError(self.time, f"non-finite outputs {bad}")
        self._last = vals
        self._last_diag = self.work.diag.copy()
        return vals

    def _compute_outputs(self, vz0: float) -> np.ndarray:
        """The output vector (port order) of the current state, no step behind it (after
        creation, a restore or a release: the step's own are :func:`.outputs.step_outputs`')."""
        values = np.zeros(len(self.output_names))
        output_vector(self.bodies, self.index.chassis, self._layout, self.work.bu_acc,
                      self.work.wh_acc, self.ground.sinkage, self.ground.acc_pressure, vz0,
                      0.0, None, None, values)
        self._rut_into(values)
        return values

    def rut_outputs(self) -> dict[str, float]:
        """``rut_depth_*`` and ``rut_profile_*`` [m], behind each track's rear hub (terrain/
        rut_outputs.py; 0 with the paper's per-contact ground, which keeps no rut)."""
        slots = self._rut_slots
        values = np.zeros(len(self.output_names))
        self._rut_into(values)
        names = self.output_names
        every = range(len(names))
        picked = [*slots.depth, *every[slots.profile[0]], *every[slots.profile[1]]]
        return {names[i]: float(values[i]) for i in picked}

    def _rut_into(self, values: np.ndarray) -> None:
        """The rut outputs into their slots of the output vector ``values`` (the step's
        compiled :func:`.outputs.rut_into`)."""
        if self.memory is not None:
            p = self._out_pack
            rut_into(self.bodies.q, self.bodies.r, self.index.chassis, self.memory.field,
                     p.rut_slots, p.rut_geo, values)

    def outputs(self) -> dict[str, float]:
        """Outputs of the last step (after creation: of the settled state)."""
        return dict(zip(self.output_names, (float(x) for x in self._last), strict=True))

    # ------------------------------------------------------------------ state
    def get_state(self) -> StateImage:
        """Deep copy of the complete state (layout: :meth:`_state_shapes`)."""
        b = self.bodies
        arrays = {"r": b.r, "q": b.q, "v": b.v, "w": b.w, "mass": b.mass,
                  "inertia": b.inertia, "soil": self.ground.state, "brake": self.brake_z,
                  "work": self.work_total, "last_outputs": self._last,
                  "last_diagnostics": self._last_diag, "inputs": self._hold.values}
        for s, (el, _) in self.user_elements.items():
            if hasattr(el, "get_state"):
                arrays[f"user__{s}"] = np.asarray(el.get_state(), dtype=np.float64)
        if self.memory is not None:  # the ground memory, as its exact bytes
            arrays["ground"] = np.frombuffer(self.memory.to_bytes(), dtype=np.uint8)
        return StateImage(self.fidelity, self.time, arrays).copy()

    def _state_shapes(self) -> dict[str, tuple[int, ...]]:
        b = self.bodies
        shapes = {n: getattr(b, n).shape for n in ("r", "q", "v", "w", "mass", "inertia")}
        shapes.update(soil=self.ground.state.shape, brake=(2,), work=(2,),
                      last_outputs=self._last.shape, last_diagnostics=self._last_diag.shape,
                      inputs=self._hold.values.shape)
        return shapes

    def set_state(self, state: StateImage) -> None:
        """Restore a state from :meth:`get_state` (copied in; the vehicle keeps no alias).

        Raises
        ------
        ParameterError
            An image of another fidelity or of a vehicle with other body or link counts.
        """
        try:
            state.check(self.fidelity, self._state_shapes())
        except ValueError as exc:
            raise ParameterError("Vehicle.set_state", "state", str(exc)) from None
        a = state.arrays
        if ("ground" in a) != (self.memory is not None):
            raise ParameterError("Vehicle.set_state", "state",
                                 "state image of a vehicle with another shear_memory setting")
        b = self.bodies
        for name in ("r", "q", "v", "w", "mass", "inertia"):
            getattr(b, name)[:] = a[name]
        self.ground.state[:] = a["soil"]
        if "ground" in a:
            self.memory = GroundMemory.from_bytes(a["ground"].tobytes(), where="state image")
            self.ground = self.ground._replace(field=self.memory.field)
        self.brake_z[:] = a["brake"]
        self.work_total[:] = a["work"]
        self._last = np.array(a["last_outputs"], dtype=np.float64)
        self._last_diag = np.array(a["last_diagnostics"], dtype=np.float64)
        self._hold.values[:] = a["inputs"]
        self.time = float(state.time)
        for s, (el, _) in self.user_elements.items():
            if f"user__{s}" in a and hasattr(el, "set_state"):
                el.set_state(a[f"user__{s}"].copy())

    def set_chassis_velocity(self, linear: np.ndarray, angular: np.ndarray) -> None:
        """Give the chassis and the hubs on it (sprockets, idlers) a rigid motion.

        Parameters
        ----------
        linear : array_like
            [3] world velocity of the chassis mass centre [m/s].
        angular : array_like
            [3] world angular velocity of the chassis [rad/s]; the hubs keep their spin
            relative to the chassis.
        """
        b, idx = self.bodies, self.index
        c = idx.chassis
        a = rotation_matrix(b.q[c])
        lin, ang = np.asarray(linear, dtype=float), np.asarray(angular, dtype=float)
        old_lin, old_ang = b.v[c].copy(), a @ b.w[c]
        for r in (*idx.sprockets, *idx.idlers):
            arm = b.r[r] - b.r[c]
            b.v[r] += lin - old_lin + np.cross(ang - old_ang, arm)
            b.w[r] += rotation_matrix(b.q[r]).T @ (ang - old_ang)
        b.v[c] = lin
        b.w[c] = a.T @ ang

    def body_poses(self) -> BodyPoses:
        """Every body's pose now, with each link's mean ground pressure over the last step
        (sub-area mean) [Pa] and the force in the pin ahead of it [N]."""
        b = self.bodies
        pins = np.concatenate(self.element_map.pins)
        pin_force = np.sqrt(np.einsum("ij,ij->i", self.work.bu_acc[pins],
                                      self.work.bu_acc[pins]))
        return BodyPoses(self.time, b.r.copy(), b.q.copy(), self.index.n_links,
                         self.ground.acc_pressure.mean(axis=1), pin_force,
                         (self.index.n_wheels, self.index.n_rollers))

    # ------------------------------------------------------------------ diagnostics
    def kinetic_energy(self) -> float:
        """Kinetic energy of all bodies [J]."""
        b = self.bodies
        return float(0.5 * np.sum(b.mass * np.sum(b.v**2, axis=1))
                     + 0.5 * np.sum(b.inertia * b.w**2))

    def energy_terms(self) -> tuple[float, float, float]:
        """(kinetic, gravity potential, elastic) energy of the current state [J]."""
        out = np.zeros(3)
        b = self.bodies
        scratch = make_work(self.index.n_bodies, self.model)
        energy(b.r, b.q, b.v, b.w, b.mass, b.inertia, self.model, scratch, self.rs_extra,
               self.ts_extra, out)
        return float(out[0]), float(out[1]), float(out[2])

    def ground_vertical_force(self) -> float:
        """Σ world-z ground force on all links, mean over the last step [N]."""
        return float(np.sum(self.ground.acc_force[:, 2]))

    def ground_moment_about_com(self) -> np.ndarray:
        """Moment of the ground reaction about the whole-vehicle mass centre (mean force of
        the last step at the link origins + soil moments of its last sub-step) [N·m]."""
        b = self.bodies
        com = (b.mass[:, None] * b.r).sum(axis=0) / b.mass.sum()
        g = self.ground
        return np.cross(b.r[g.links] - com, g.acc_force).sum(axis=0) + g.moment.sum(axis=0)

    def diagnostics(self) -> dict[str, float]:
        """Energy terms, input work, drift and penetration checks of the current state.

        Keys: :data:`~..vehicle.DIAGNOSTIC_KEYS` and those of the class docstring.
        """
        ke, pe, el = self.energy_terms()
        d = self._last_diag
        return {
            "kinetic_energy": ke, "potential_energy": pe, "elastic_energy": el,
            "total_energy": ke + pe + el,
            "work_in": float(self.work_total[0]), "brake_dissipation": float(self.work_total[1]),
            "max_pin_stretch": float(d[system.DIAG_PIN_STRETCH]),
            "max_hub_offset": float(d[system.DIAG_HUB_OFFSET]),
            "max_penetration": float(d[system.DIAG_PENETRATION]),
            "max_sinkage": float(np.max(self.ground.sinkage, initial=0.0)),
            "ground_vertical_force": self.ground_vertical_force(),
            "weight": self.vehicle_mass * self.gravity,
            "internal_step": self.internal_step, "critical_step": self.limit.h_critical,
            **self.roller_loads(),
            **track_loads(self.model, self.bodies, self.index,
                          self.data.track.link_mass * self.gravity),
        }

    def roller_loads(self) -> dict[str, float]:
        """``roller_load_<side>_<k>``: mean radial force of the top run on each support
        roller over the last step [N] (k = 1 front; none without rollers)."""
        f = self.work.wh_acc[self.element_map.rollers]                    # [2, r, 3]
        loads = np.sqrt((f * f).sum(axis=-1))
        return {f"roller_load_{side}_{k + 1}": float(loads[s, k])
                for s, side in enumerate(("left", "right")) for k in range(loads.shape[1])}

    def soil_pressure_profile(self) -> dict[str, np.ndarray]:
        """Ground pressure along both tracks (paper Fig. 7), mean over the last step.

        Returns
        -------
        dict
            ``x_left``, ``x_right``: sub-area centres along the chassis heading, measured
            forward from the chassis mass centre [m]; ``z_left``, ``z_right``: their height
            along the chassis z axis from the mass centre [m] (tells the lower run from the
            top run); ``pressure_left``, ``pressure_right``
            [Pa]; ``sinkage_left``, ``sinkage_right`` [m] (flattened per sub-area, sorted
            by position).
        """
        b = self.bodies
        ac = rotation_matrix(b.q[self.index.chassis])
        out: dict[str, np.ndarray] = {}
        g = self.ground
        off = self.data.geometry.link_sub_offsets
        n_left = self.index.links[0].stop - self.index.links[0].start
        for side, name in enumerate(("left", "right")):
            sl = self.index.links[side]
            rows = slice(0, n_left) if side == 0 else slice(n_left, g.links.shape[0])
            a = rotation_matrix(b.q[sl])
            pts = b.r[sl][:, None, :] + np.einsum("lij,sj->lsi", a, off)
            rel = pts - b.r[self.index.chassis]
            x = (rel @ ac[:, 0]).ravel()
            order = np.argsort(x)
            out[f"x_{name}"] = x[order]
            out[f"z_{name}"] = (rel @ ac[:, 2]).ravel()[order]
            out[f"pressure_{name}"] = g.acc_pressure[rows].ravel()[order]
            out[f"sinkage_{name}"] = g.sinkage[rows].ravel()[order]
        return out

    # ------------------------------------------------------------------ settling
    def relax(self, duration: float, brake_torque: float) -> None:
        """Integrate ``duration`` [s] braked at ``brake_torque`` [N·m] with the settling
        damping :data:`RELAX_RATE` (see :mod:`..settling`); the held inputs are untouched."""
        brakes = np.zeros(len(INPUT_NAMES))
        brakes[INPUT_NAMES.index("brake_torque_left")] = brake_torque
        brakes[INPUT_NAMES.index("brake_torque_right")] = brake_torque
        self._advance(duration, brakes, relax=RELAX_RATE)

    def end_settle(self) -> None:
        """Start from the settled pose: unsheared soil, brakes, work and time at 0."""
        self.ground.state[:, :, S_J_LONG] = 0.0
        self.ground.state[:, :, S_J_LAT] = 0.0
        if self.memory is not None:
            self.memory.clear_shear()
        self.brake_z[:] = 0.0
        self.work_total[:] = 0.0
        self.time = 0.0

    def settle(self, criterion: SettleCriterion | None = None) -> SettleReport:
        """Relax to static equilibrium with the shared criterion (:func:`..settling.settle`)."""
        self.settle_report = settle(self, criterion, self.gravity)
        self._refresh_outputs()
        return self.settle_report

    def start_rolling(self, speed: float) -> None:
        """Set the vehicle rolling rigidly forward at ``speed`` [m/s] from its current pose.

        The velocity field is the assembly's rigid-rolling one (hubs and arms at ``speed``,
        wheels and sprockets spinning, links moving along the chain path, the lower run at
        rest on the ground), taken for the assembled pose: settling moves bodies by
        millimetres, so the field differs from exact rolling by that little.
        """
        moving, _, _ = assemble(self.data, self.terrain, float(self._pose[0]),
                                float(self._pose[1]), float(self._pose[2]), float(speed))
        self.bodies.v[:] = moving.v
        self.bodies.w[:] = moving.w
        self.ground.state[:, :, S_J_LONG] = 0.0
        self.ground.state[:, :, S_J_LAT] = 0.0
        self._refresh_outputs()

    def _refresh_outputs(self) -> None:
        c = self.index.chassis
        self._last = self._compute_outputs(float(self.bodies.v[c, 2]))


def create_detailed(options: VehicleOptions) -> DetailedVehicle:
    """Build a detailed vehicle from :class:`~..vehicle.VehicleOptions` (see there).

    Settles at rest first (when ``options.settle``), then sets the initial speed.
    """
    o = options
    data = load_vehicle(o.vehicle_file or None)
    soil_p = o.soil if isinstance(o.soil, SoilParameters) else load_soil(str(o.soil))
    terr = flat() if o.terrain is None else o.terrain
    pose = (float(o.initial_position[0]), float(o.initial_position[1]), float(o.initial_yaw))
    bodies, index, report = assemble(data, terr, *pose, 0.0)
    memory = start_memory(o.shear_memory, o.ground_state)
    veh = DetailedVehicle(data, terr, soil_p, bodies, index, report, o.internal_step, pose,
                          memory)
    if o.settle:
        veh.settle()
    if o.initial_speed != 0.0:
        veh.start_rolling(o.initial_speed)
    return veh

