"""The vehicle as a co-simulation slave: a thin adapter over the Vehicle API.

The same class makes the FMI 2.0 and the FMI 3.0 FMU (``fmi_support`` adds the version's
adapter); FMI 3.0 shows the road-wheel loads as two arrays of five, units with display units,
and a terminal per sprocket.

Ports are those of :mod:`..ports` (units in the model description); parameters those of
:mod:`.parameters`, checked when initialisation ends (a bad value gives an error status with
a message naming the parameter, in either version). The FMU state is the vehicle's complete
:class:`..state_image.StateImage`, whichever the fidelity, as exact bytes. Inputs follow the
vehicle's one rule (:class:`..inputs.InputHold`): an input keeps its last value until it is set
again, and is its start value (0) before it is first set. The
torque inputs act through the dynamics only, so no output depends directly on an input.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

from ...fmi_support import GuardedSlave, Signal, Terminal
from ...fmi_support.compiled import mismatch
from ...fmi_support.resources import resource_path
from ..errors import DataFileError, ParameterError
from ..ports import BUILT_IN_STATIONS, DISPLAY_UNITS, INPUTS, OUTPUTS, rut_profile_note
from ..poses import PoseRecorder
from ..state_image import StateImage
from ..vehicle import VehicleOptions, create_vehicle
from ..vehicle_data import load_vehicle
from .parameters import build_soil, build_terrain, parameter_table

_NON_NEGATIVE = {"brake_torque_left", "brake_torque_right"}


def _path(value: str) -> str:
    return str(resource_path(value)) if value.startswith("file:") else value


class TrackedVehicle(GuardedSlave):
    """Tracked vehicle (default M113) on deformable soil, FMI 2.0 / 3.0 co-simulation."""

    INPUTS: ClassVar = tuple(
        Signal(p.name, p.unit, p.description, p.start,
               min=0.0 if p.name in _NON_NEGATIVE else None,
               display_unit=DISPLAY_UNITS.get(p.name)) for p in INPUTS
    )
    OUTPUTS: ClassVar = tuple(Signal(p.name, p.unit, p.description,
                                     display_unit=DISPLAY_UNITS.get(p.name)) for p in OUTPUTS)
    # the drive of each sprocket as one connector: the power train sets the torque and
    # reads the speed (a causal, signal-based rotational flange, not an acausal one)
    TERMINALS: ClassVar = tuple(
        Terminal(f"sprocket_{side}", "org.tracked-cosim.rotationalDrive",
                 (("tau", f"sprocket_torque_{side}"), ("w", f"sprocket_speed_{side}"),
                  ("tau_brake", f"brake_torque_{side}")),
                 f"{side.capitalize()} sprocket drive: torque in (tau, N.m, positive forward; "
                 "tau_brake >= 0 opposes the motion), angular speed out (w, rad/s)")
        for side in ("left", "right")
    )
    PARAMETERS: ClassVar = parameter_table()
    FEEDTHROUGH: ClassVar = {}
    DEFAULT_EXPERIMENT: ClassVar = (0.0, 10.0, 0.01)
    _compile_note_given: ClassVar[bool] = False
    DESCRIPTION: ClassVar = ("Tracked vehicle (default M113) with link-by-link tracks on "
                             "Bekker-Janosi soil; Rubinstein & Hitron (2004). Inputs keep "
                             "their last value until set again (start value 0). "
                             + rut_profile_note())

    #: road wheels per side the output ports carry
    STATIONS: ClassVar[int] = BUILT_IN_STATIONS
    #: the vehicle file of an FMU bound to a vehicle (None: the generic FMU, the built-in M113)
    BOUND_VEHICLE: ClassVar[str | None] = None

    _recorder: PoseRecorder | None = None

    def _vehicle_file(self, params: Mapping[str, Any]) -> str:
        """The vehicle file to build: the parameter, else the bound one; refused when its
        station count is not that of the ports."""
        vehicle_file = _path(params["vehicle_file"]) or (self.BOUND_VEHICLE or "")
        try:
            n = load_vehicle(vehicle_file or None).n_wheels
        except (ParameterError, DataFileError) as exc:
            raise ParameterError("FMU parameter", "vehicle_file", str(exc)) from None
        if n != self.STATIONS:
            raise ParameterError(
                "FMU parameter", "vehicle_file",
                f"{vehicle_file} has {n} road wheels a side, this FMU's ports carry "
                f"{self.STATIONS} (road_wheel_load_left_1 ... _{self.STATIONS}); an FMI 2.0 "
                f"FMU cannot change its ports, so build one bound to that vehicle: "
                f"cosim fmu build --vehicle {vehicle_file} (cosim run does it by itself)")
        return vehicle_file

    def _start(self, params: Mapping[str, Any], start_time: float) -> Mapping[str, float]:
        self._say_if_compiling()
        vehicle_file = self._vehicle_file(params)
        try:
            self._vehicle = create_vehicle(VehicleOptions(
                fidelity=params["fidelity"],
                vehicle_file=vehicle_file or None,
                soil=build_soil(params),
                terrain=build_terrain(params),
                initial_speed=float(params["initial_speed"]),
                initial_position=(float(params["initial_x"]), float(params["initial_y"])),
                initial_yaw=float(params["initial_yaw"]),
                internal_step=float(params["internal_step"]) or None,
                settle=bool(params["settle"]),
                shear_memory=params["shear_memory"],
                ground_state=_path(params["ground_state_file"]) or None,
            ))
            self._recorder = self._open_recorder(params, vehicle_file)
        except DataFileError as exc:
            raise ParameterError("FMU parameter", "ground_state_file", str(exc)) from None
        except ParameterError as exc:
            if exc.where == "FMU parameter":
                raise
            # name the FMU parameter behind a field of create_vehicle or a data file
            field = exc.field.split("[")[0]
            name = field if field in self._params else "vehicle_file"
            raise ParameterError("FMU parameter", name, str(exc)) from None
        self._record()
        return self._vehicle.outputs()

    def _say_if_compiling(self) -> None:
        """Log why the first load will compile the kernels, when it will (once per process)."""
        resources = resource_path(getattr(self, "resources", None))
        if resources is None or TrackedVehicle._compile_note_given:
            return
        TrackedVehicle._compile_note_given = True
        why = mismatch(resources)
        if why is not None:
            # a warning, so hosts show it without debug logging: the first load is slow
            self._warn(f"{why}: compiling the vehicle kernels for this machine (once per "
                       "machine and FMU version, about a minute)")

    def _open_recorder(self, params: Mapping[str, Any], vehicle_file: str) -> PoseRecorder | None:
        old = getattr(self, "_recorder", None)
        if old is not None:
            old.close()
        if not params["pose_file"]:
            return None
        return PoseRecorder(_path(params["pose_file"]), float(params["pose_rate"]),
                            fidelity=params["fidelity"], vehicle_file=vehicle_file,
                            terrain_file=_path(params["terrain_file"]),
                            n_links=self._vehicle.body_poses().n_links,
                            stations=self._vehicle.body_poses().stations)

    def _record(self) -> None:
        """A frame when one is due (off: one attribute test per step)."""
        rec = self._recorder
        if rec is None or not rec.due(self._vehicle.time):
            return
        rec.record(self._vehicle.body_poses())
        memory = getattr(self._vehicle, "memory", None)
        if memory is not None and rec.ground_due:  # the rut, at the pose file's lower rate
            rec.record_ground(self._vehicle.time, memory.rut_cells())

    def _step(self, t: float, dt: float, inputs: Mapping[str, float]) -> Mapping[str, float]:
        out = self._vehicle.step(dt, inputs)
        self._record()
        return out

    def _output_order(self) -> tuple[str, ...] | None:
        """The model's output vector's names when it offers one (``step_values``)."""
        vehicle = getattr(self, "_vehicle", None)
        if vehicle is None or not hasattr(vehicle, "step_values"):
            return None
        return tuple(vehicle.output_names)

    def _step_values(self, t: float, dt: float, inputs: Mapping[str, float]) -> Any:
        out = self._vehicle.step_values(dt, inputs)
        if self._recorder is not None:  # off: no call
            self._record()
        return out

    def _end(self) -> None:
        """Write the ground state where ``ground_state_output`` says (multi-pass, convoys)."""
        target = self._values["ground_state_output"]
        memory = getattr(getattr(self, "_vehicle", None), "memory", None)
        if target and memory is not None:
            memory.save(_path(target))

    def _save_model(self) -> bytes:
        return self._vehicle.get_state().to_bytes()

    def _load_model(self, data: bytes) -> None:
        self._vehicle.set_state(StateImage.from_bytes(data))
        if self._recorder is not None:
            self._recorder.rewind(self._vehicle.time)

    def terminate(self) -> None:
        """End the run; the pose file gets its last frames."""
        if getattr(self, "_recorder", None) is not None:
            self._recorder.close()
        super().terminate()
