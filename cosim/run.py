"""Run one scenario end to end: components, wiring, master, results, summary, plots.

:func:`run` reads top to bottom as what happens::

    resolved scenario -> out_dir/scenario.toml
    the system: the built-in driver, power train and vehicle FMU (built or fetched from the
      content cache) that ``system.builtin`` keeps, and the scenario's [[components]]
    wiring by port name (+ the scenario's explicit connections), checked before the first step
    master run, streaming out_dir/results.csv (+ results.units.json) with a progress bar
    out_dir/summary.json (wall time, macro steps, real-time factor, final state, metrics)
    out_dir/*.png (time histories; the FFT of paper Fig. 8 when asked)
    out_dir/replay.html, side_view.gif (from poses.npz, recorded by the vehicle FMU) when asked

A Ctrl-C or a failing component stops the master at the last accepted macro step: the rows
computed so far are already on disk, ``summary.json`` says where and why it stopped, and
the summary reports ``completed = False`` (the command line exits non-zero).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from fmus.tracked_vehicle.errors import TrackedVehicleError

from . import columns, report
from .components.base import Component
from .components.driver import DriverComponent, Event, Schedule, Table
from .errors import CosimError
from .master.algorithms import AdaptiveStep, Algorithm, Iteration
from .master.observers import LastValues, ProgressBar
from .scenario import Scenario
from .scenario.schema import DRIVER, POWERTRAIN, VEHICLE, ComponentSection
from .scenario.terrain_spec import terrain_file_text
from .sprocket import scenario_sprocket_radius, with_sprocket_radius
from .trust import call_factory, is_code_reference, load_callable, require_trust

RESULTS_FILE = "results.csv"
SCENARIO_FILE = "scenario.toml"
SUMMARY_FILE = "summary.json"
TERRAIN_FILE = "terrain.toml"
GROUND_STATE_FILE = "ground_state.npz"
POSE_FILE = "poses.npz"

VehicleFactory = Callable[[Scenario, Path], Component]
"""Makes the vehicle component from a scenario, given the run folder (tests pass a fake)."""


@dataclass
class RunSummary:
    """What a run did and where it put things (also written as ``summary.json``).

    Parameters
    ----------
    out_dir : Path
        The run folder.
    completed : bool
        True when the run reached the stop time.
    interrupted : bool
        True when stopped by Ctrl-C.
    stopped_at : float
        Simulated time of the last accepted macro step [s].
    reason : str
        Why it stopped ("completed", "interrupted", or the error message).
    wall_time : float
        Wall-clock time of the master run [s], initialisation included.
    first_step_wall_time : float
        Wall-clock time from the start point to the end of the first macro step [s]: where
        one-off costs show (FMU instantiation, compiling the physics kernels).
    macro_steps : int
        Accepted macro steps.
    rejected_steps : int
        Macro steps rejected and redone (adaptive stepping).
    real_time_factor : float
        Simulated seconds per wall-clock second over the steps after the first (the steady
        rate; the whole run's rate is ``stopped_at / wall_time``).
    final_state : dict
        Last recorded value of every recorded port (SI).
    metrics : dict
        Key numbers from :func:`cosim.report.key_metrics` (SI).
    files : dict
        Name -> path of everything written.
    master : dict
        The master's own account (:meth:`cosim.master.RunResult.summary`): iterations,
        smallest/largest step, time per component.
    """

    out_dir: Path
    completed: bool
    interrupted: bool
    stopped_at: float
    reason: str
    wall_time: float
    first_step_wall_time: float
    macro_steps: int
    rejected_steps: int
    real_time_factor: float
    final_state: dict[str, float] = field(default_factory=dict)
    metrics: dict[str, float | None] = field(default_factory=dict)
    files: dict[str, str] = field(default_factory=dict)
    master: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> str:
        """The summary as JSON (non-finite numbers written as null)."""

        def clean(value: Any) -> Any:
            if isinstance(value, float) and not math.isfinite(value):
                return None
            if isinstance(value, dict):
                return {k: clean(v) for k, v in value.items()}
            return str(value) if isinstance(value, Path) else value

        return json.dumps(clean(asdict(self)), indent=2) + "\n"

    def report_lines(self) -> list[str]:
        """What the command line prints after the run."""
        status = (
            "[green]completed[/]" if self.completed
            else f"[red]stopped at t = {self.stopped_at:.6g} s[/] ({self.reason})"
        )
        lines = [
            f"Run {status}: {self.macro_steps} macro steps in {self.wall_time:.3g} s wall "
            f"(first step {self.first_step_wall_time:.3g} s; then "
            f"{self.real_time_factor:.3g} simulated s per wall s)",
        ]
        m = self.metrics
        if m.get("max_speed") is not None:
            lines.append(
                f"  speed max {m['max_speed']:.3f} m/s, mean {m['mean_speed']:.3f} m/s; "
                f"distance {m['distance']:.3f} m"
            )
        if m.get("rms_vertical_acceleration") is not None:
            lines.append(
                f"  vertical acceleration RMS {m['rms_vertical_acceleration']:.4g} m/s2; "
                f"max |pitch| {math.degrees(m.get('max_abs_pitch') or 0.0):.3g} deg"
            )
        lines.append(f"Results in {self.out_dir}:")
        lines += [f"  {name:<16} {path}" for name, path in self.files.items()]
        return lines


# -- components -------------------------------------------------------------------------

def fmu_cache_dir(fmi_version: int = 2) -> Path:
    """Where built FMUs are kept (``$TRACKED_COSIM_CACHE`` or the user cache); FMI 3.0 ones
    in the subfolder ``fmi3`` (same file names)."""
    root = os.environ.get("TRACKED_COSIM_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "tracked-cosim"
    )
    return Path(root) / "fmu" / ("fmi3" if fmi_version == 3 else "")


def vehicle_parameters(scenario: Scenario, out_dir: Path) -> dict[str, Any]:
    """FMU parameters from the scenario: everything the vehicle needs, by FMU name.

    The ground goes as the terrain description file :func:`run` writes into the run folder
    (``terrain.toml``: the scenario's terrain with its soil patches, one self-contained file);
    the vehicle writes its ground memory into the run folder when the run ends
    (``ground_state.npz``), and starts from ``terrain.ground_state`` when given.
    """
    params = common_vehicle_parameters(scenario)
    params.update({"vehicle_file": scenario.vehicle.file,
                   "soil": scenario.soil.file or scenario.soil.name,
                   "terrain_file": str(out_dir / TERRAIN_FILE),
                   "ground_state_file": scenario.terrain.ground_state,
                   "ground_state_output": str(out_dir / GROUND_STATE_FILE)})
    if scenario.plots.replay or scenario.plots.animation:
        params.update({"pose_file": str(out_dir / POSE_FILE),
                       "pose_rate": scenario.plots.pose_rate})
    return params


def common_vehicle_parameters(scenario: Scenario) -> dict[str, Any]:
    """The vehicle FMU parameters that need no file: fidelity, initial pose and speed,
    internal step, soil value overrides (shared by :func:`vehicle_parameters` and the SSP
    export)."""
    v = scenario.vehicle
    params: dict[str, Any] = {
        "fidelity": v.fidelity,
        "initial_speed": v.initial_speed,
        "initial_x": v.initial_position[0],
        "initial_y": v.initial_position[1],
        "initial_yaw": v.initial_yaw,
    }
    if v.internal_step is not None:
        params["internal_step"] = v.internal_step
    params.update({f"soil_{name}": value for name, value in scenario.soil.overrides.items()})
    return params


def vehicle_from_fmu(scenario: Scenario, out_dir: Path) -> Component:
    """The vehicle FMU (built when its sources changed, else taken from the cache): the
    generic one, or, for a vehicle file with another road-wheel count than its ports, an FMU
    bound to that file (cached per file content)."""
    from .components.fmu3 import open_fmu

    path = vehicle_fmu_path(scenario.vehicle.file, scenario.vehicle.fmi)
    return open_fmu(path, name=VEHICLE, parameters=vehicle_parameters(scenario, out_dir))


def vehicle_fmu_path(vehicle_file: str, fmi: int) -> Path:
    """The FMU that runs ``vehicle_file`` ("" = the built-in vehicle), built if needed."""
    from fmus.tracked_vehicle.fmu import build_bound_fmu, build_fmu
    from fmus.tracked_vehicle.ports import BUILT_IN_STATIONS
    from fmus.tracked_vehicle.vehicle_data import load_vehicle

    cache = fmu_cache_dir(fmi)
    if not vehicle_file or load_vehicle(vehicle_file).n_wheels == BUILT_IN_STATIONS:
        return build_fmu(cache, fmi_version=fmi)
    digest = hashlib.sha256(Path(vehicle_file).read_bytes()).hexdigest()[:16]
    return build_bound_fmu(vehicle_file, cache / "bound" / digest, fmi_version=fmi)


def powertrain_component(scenario: Scenario, code_stand_in: bool = False) -> Component:
    """The built-in power train (``[powertrain]``), built for the vehicle's sprocket."""
    return powertrain_model(scenario.powertrain.model, scenario.powertrain.parameters,
                            POWERTRAIN, "powertrain.parameters",
                            _CodeSite(scenario, "powertrain.model", code_stand_in),
                            sprocket_radius=scenario_sprocket_radius(scenario))


@dataclass(frozen=True)
class _CodeSite:
    """Where a power train named as code was written, and whether to stand in for it."""

    scenario: Scenario
    key: str
    stand_in: bool = False  # validate: the contract's ports, nothing imported

    def locate(self, model: str) -> tuple[str, int | None]:
        found = next((ref for ref in self.scenario.code_references if ref[0] == self.key),
                     None)
        return (found[2], found[3]) if found else (self.scenario.source, None)


def powertrain_model(model: str, parameters: dict[str, Any], name: str,
                     key: str, site: _CodeSite | None = None, *,
                     sprocket_radius: float | None = None) -> Component:
    """A power train: an FMU, a registered name, or ``package.module:factory``.

    ``parameters`` are FMU parameters for an FMU and python-control parameters
    (``sys.params``) for a python-control model; a name the model does not have is refused
    with an error at ``key``. A power train named as code is imported only when the user
    trusts code (:mod:`cosim.trust`) and checked against the contract before anything else.
    ``sprocket_radius`` [m], the driven vehicle's N p / 2π, is given to a factory that
    declares the keyword and set as the parameter of an FMU that has it
    (:mod:`cosim.sprocket`).
    """
    params = dict(parameters)
    if model.endswith(".fmu"):  # FMI 2.0 or 3.0
        from .components.fmu3 import open_fmu

        params = with_sprocket_radius(params, sprocket_radius, model, key)
        return open_fmu(model, name=name, parameters=params)
    from powertrain import contract, registry

    from .components.iosystem import IOSystemComponent

    if is_code_reference(model):
        if site is not None and site.stand_in:
            return _contract_ports(name)
        system = _trusted_powertrain(model, site, sprocket_radius)
    else:
        system = registry.load(model, sprocket_radius=sprocket_radius)
    known = dict(getattr(system, "params", {}) or {})
    unknown = sorted(set(params) - set(known))
    if unknown:
        raise CosimError(
            f"{key}: '{model}' has no parameter(s) {unknown} "
            f"(its parameters: {', '.join(known) or 'none'})"
        )
    ports = [*system.input_labels, *system.output_labels]
    units = {p: contract.unit(p) for p in ports if contract.unit(p)}
    return IOSystemComponent(system, name=name, params=params or None, units=units)


def _contract_ports(name: str) -> Component:
    """The power-train contract's ports, standing in for a power train named as code."""
    from powertrain import contract

    from .components.base import Causality, PortSpec
    from .components.ports_only import PortsOnly

    ports = [PortSpec(p.name, Causality.INPUT, p.unit) for p in contract.INPUTS]
    ports += [PortSpec(p.name, Causality.OUTPUT, p.unit, depends_on=())
              for p in contract.OUTPUTS + contract.DIAGNOSTICS]
    return PortsOnly(name, ports)


def _trusted_powertrain(model: str, site: _CodeSite | None,
                        sprocket_radius: float | None = None) -> Any:
    """A power train from ``module:factory`` or ``file.py:factory``, only if code is trusted;
    its result is checked against the contract before anything else happens."""
    from powertrain import registry
    from powertrain.contract import check_contract

    key = site.key if site is not None else "powertrain.model"
    file, line = site.locate(model) if site is not None else ("", None)
    require_trust(file, key, model, line)
    factory = load_callable(model, file, key)
    system = call_factory(lambda: registry.build(factory, sprocket_radius), file, key, model)
    check_contract(system, model)
    return system


def driver_component(scenario: Scenario) -> DriverComponent:
    """Speed reference and steering tables as the driver component."""
    d = scenario.driver
    return DriverComponent(
        speed=Schedule(Table(d.speed.points, "driver.speed"), d.speed.over),
        steer=Schedule(Table(d.steering.points, "driver.steering"), d.steering.over),
        name=DRIVER,
    )


def scenario_component(section: ComponentSection, index: int,
                       site: _CodeSite | None = None,
                       sprocket_radius: float | None = None) -> Component:
    """One ``[[components]]`` entry: an FMU (parameters, input starts) or a power train
    (built for the built-in vehicle's sprocket, if the system has one)."""
    if section.powertrain:
        return powertrain_model(section.powertrain, section.parameters, section.name,
                                f"components.{index}.parameters", site,
                                sprocket_radius=sprocket_radius)
    from .components.fmu3 import open_fmu  # FMI 2.0 or 3.0

    return open_fmu(section.fmu, name=section.name, parameters=dict(section.parameters),
                    start=dict(section.start))


def system_components(scenario: Scenario, out_dir: Path,
                      vehicle_factory: VehicleFactory,
                      code_stand_in: bool = False) -> list[Component]:
    """Every component of the scenario's system, built-in ones first.

    ``code_stand_in``: a power train named as code is its contract's port table, nothing
    imported (``cosim validate``). Components made before a failing one are terminated
    before the error goes on.
    """
    makers: list[Callable[[], Component]] = []
    if DRIVER in scenario.builtin:
        makers.append(lambda: driver_component(scenario))
    if POWERTRAIN in scenario.builtin:
        makers.append(lambda: powertrain_component(scenario, code_stand_in))
    if VEHICLE in scenario.builtin:
        makers.append(lambda: vehicle_factory(scenario, out_dir))
    radius = scenario_sprocket_radius(scenario)
    makers += [lambda c=c, i=i: scenario_component(
                   c, i, _CodeSite(scenario, f"components.{i}.powertrain", code_stand_in),
                   radius)
               for i, c in enumerate(scenario.components)]
    components: list[Component] = []
    try:
        for make in makers:
            components.append(make())
    except BaseException:
        for component in components:
            component.terminate()
        raise
    return components


def vehicle_ports(scenario: Scenario, out_dir: Path) -> Component:
    """The vehicle FMU's port table (its contract), standing in for it in checks."""
    from fmus.tracked_vehicle.ports import INPUTS, OUTPUTS

    from .components.base import Causality, PortSpec
    from .components.ports_only import PortsOnly

    ports = [PortSpec(p.name, Causality.INPUT, p.unit, start=p.start, description=p.description)
             for p in INPUTS]
    names = {p.name: p.name for p in OUTPUTS}
    arrays: dict[str, list[str]] = {}
    if scenario.vehicle.fmi == 3:  # element k of an FMI 3.0 array is the port a[k]
        from fmus.fmi_support.fmi3 import array_groups

        for base, elements in array_groups(list(names)):
            if len(elements) > 1:
                arrays[base] = [f"{base}[{k}]" for k in range(1, len(elements) + 1)]
                names.update(zip(elements, arrays[base], strict=True))
    ports += [PortSpec(names[p.name], Causality.OUTPUT, p.unit, depends_on=(),
                       description=p.description) for p in OUTPUTS]
    component = PortsOnly(VEHICLE, ports, can_save_state=True)
    component.arrays = arrays  # type: ignore[attr-defined]  # for whole-array links
    return component


def check_system(scenario: Scenario) -> Any:
    """Check the scenario's system without running it: every FMU's model description is
    read, every connection's names, types and units, algebraic loops, the algorithm against
    what the components can do, the events' targets.

    Returns
    -------
    cosim.master.Master
        Configured and never run (its ``wiring`` describes the system).

    Raises
    ------
    ScenarioError
        Naming the scenario file and what is wrong with the system.
    """
    from .errors import ScenarioError

    components: list[Component] = []
    try:
        components = system_components(scenario, Path("."), vehicle_ports, code_stand_in=True)
        return system_master(scenario, components)
    except ScenarioError:
        raise
    except CosimError as exc:
        raise ScenarioError(scenario.source, "", f"the system does not check: {exc}") from None
    finally:
        for component in components:
            component.terminate()


def system_master(scenario: Scenario, components: Sequence[Component]) -> Any:
    """The scenario's master over ``components``: its connections, its algorithm (at the
    components' sample period), its events and its wiring rule.

    Returns
    -------
    cosim.master.Master
        Configured, not run; the components stay the caller's to terminate on error.
    """
    from .master import Master

    sample_period = max((_sample_period(c) for c in components), default=0.0)
    return Master(list(components), connections=connections(scenario),
                  algorithm=algorithm(scenario, sample_period), events=events(scenario),
                  wire_by_name=scenario.system.wire_by_name)


def connections(scenario: Scenario) -> dict[str, str]:
    """Explicit links ``{target: source}`` (``component.port``) from the components section."""
    links: dict[str, str] = {}
    for comp in scenario.components:
        links.update({f"{comp.name}.{port}": source for port, source in comp.inputs.items()})
        links.update({target: f"{comp.name}.{port}" for port, target in comp.outputs.items()})
    return links


def events(scenario: Scenario) -> list[Event]:
    """The driver's timed events (set: ramp 0)."""
    return [Event(time=e.time, target=e.target, value=e.value, ramp=e.duration)
            for e in scenario.driver.events]


def algorithm(scenario: Scenario, sample_period: float = 0.0) -> Algorithm:
    """The master algorithm the scenario asks for.

    ``jacobi``, ``gauss_seidel``, ``iterative`` and ``adaptive`` as
    :class:`~cosim.master.Algorithm` has them; ``iterative`` and ``adaptive`` step in
    Gauss–Seidel order; ``iterative`` repeats each
    macro step until the coupling converges, ``adaptive`` sizes the step from the coupling
    error between ``min_step`` and ``max_step``.

    Parameters
    ----------
    scenario : Scenario
        The ``[master]`` section is used.
    sample_period : float
        Sample period of a discrete-time component [s] (0: none). Every macro step must be a
        whole number of sample periods: checked here for a fixed step, and used as the tick of
        the adaptive time grid.

    Raises
    ------
    CosimError
        A macro step or ``min_step`` that is not a whole multiple of the sample period.
    """
    m = scenario.master
    if sample_period > 0:
        for key in ("min_step",) if m.algorithm == "adaptive" else ("macro_step",):
            value = getattr(m, key)
            ratio = value / sample_period
            if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9 * ratio:
                raise CosimError(
                    f"master.{key} = {value:g} s: the power train samples every "
                    f"{sample_period:g} s, so the macro step must be a whole multiple of it"
                )
    scheme = "jacobi" if m.algorithm == "jacobi" else "gauss-seidel"
    iteration = (
        Iteration(max_iterations=m.max_iterations, rtol=m.tolerance, atol=m.absolute_tolerance)
        if m.algorithm == "iterative" else None
    )
    adaptive = (
        AdaptiveStep(min_step=m.min_step, max_step=m.max_step, rtol=m.tolerance,
                     atol=m.absolute_tolerance, tick=sample_period or None)
        if m.algorithm == "adaptive" else None
    )
    # Components the scenario's order leaves out follow it, in the order they were created;
    # built-in components the system does not have drop out of the (default) order.
    names = scenario.component_names
    order = (*(n for n in m.order if n in names), *(n for n in names if n not in m.order))
    return Algorithm(step=m.macro_step, scheme=scheme, order=order,
                     extrapolation=m.extrapolation_order, iteration=iteration, adaptive=adaptive,
                     input_derivatives=m.input_derivatives)


# -- the run ----------------------------------------------------------------------------

def run(
    scenario: Scenario,
    out_dir: str | Path,
    *,
    progress: bool = True,
    vehicle_factory: VehicleFactory = vehicle_from_fmu,
) -> RunSummary:
    """Run a scenario and write its results.

    Parameters
    ----------
    scenario : Scenario
        From :func:`cosim.scenario.load_scenario`.
    out_dir : str or Path
        Run folder (created): ``results.csv``, ``results.units.json``, ``scenario.toml``,
        ``terrain.toml``, ``summary.json``, plots.
    progress : bool
        Show a progress bar on the terminal.
    vehicle_factory : callable
        Makes the vehicle component; the vehicle FMU by default.

    Returns
    -------
    RunSummary
        Also written to ``summary.json``; ``completed`` is False when the run stopped early.

    Raises
    ------
    CosimError, TrackedVehicleError, PowertrainError
        For a problem found before the first macro step (building, loading, wiring,
        initialisation): nothing was computed, so there is nothing to keep but
        ``scenario.toml``.
    """
    from .master.observers import CsvWriter

    for key, code, file, line in scenario.code_references:  # before anything is written
        require_trust(file, key, code, line)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {"scenario": str(out_dir / SCENARIO_FILE)}
    (out_dir / SCENARIO_FILE).write_text(scenario.resolved_toml(), encoding="utf-8")
    # never leave an older run's file looking new
    for stale in (RESULTS_FILE, SUMMARY_FILE, POSE_FILE):
        (out_dir / stale).unlink(missing_ok=True)
    if scenario.has_vehicle:  # the ground the vehicle FMU reads
        (out_dir / TERRAIN_FILE).write_text(terrain_file_text(scenario), encoding="utf-8")
        files["terrain"] = str(out_dir / TERRAIN_FILE)

    components = system_components(scenario, out_dir, vehicle_factory)
    try:
        master = system_master(scenario, components)
    except BaseException:
        for component in components:
            component.terminate()
        raise
    labels = master.wiring.output_labels
    writer = CsvWriter(out_dir / RESULTS_FILE, columns=recorded_columns(scenario, labels),
                       every=scenario.outputs.decimation, strings=master.wiring.string_labels)
    last = LastValues()
    master.observers.extend([writer, last, ProgressBar(scenario.master.stop_time, progress)])
    result = master.run(scenario.master.stop_time, t0=scenario.master.start_time)

    if result.status == "failed" and not (out_dir / RESULTS_FILE).exists():
        raise _before_first_step(result)
    files["results"] = str(out_dir / RESULTS_FILE)
    files["units"] = str(writer.units_path)
    if writer.strings_path.is_file():
        files["strings"] = str(writer.strings_path)
    results = report.read_results(out_dir / RESULTS_FILE)
    summary = RunSummary(
        out_dir=out_dir,
        completed=result.ok,
        interrupted=result.status == "interrupted",
        stopped_at=result.t_end,
        reason=result.reason,
        wall_time=result.wall_time,
        first_step_wall_time=last.first_step_wall_time(),
        macro_steps=result.macro_steps,
        rejected_steps=result.rejected_steps,
        real_time_factor=last.steady_rate(),
        final_state=last.as_dict(),
        metrics=report.key_metrics(results),
        master=result.summary(),
    )
    summary.files = files
    _ground_pictures(scenario, out_dir, results, summary)
    _plots(scenario, results, out_dir, summary)
    files["summary"] = str(out_dir / SUMMARY_FILE)
    (out_dir / SUMMARY_FILE).write_text(summary.to_json(), encoding="utf-8")
    return summary


def _ground_pictures(scenario: Scenario, out_dir: Path, results: report.Results,
                     summary: RunSummary) -> None:
    """Rut-depth map (PNG) and rut profiles under each track (CSV) from the ground state the
    vehicle wrote; a ground that cannot be drawn is noted, never fatal."""
    path = out_dir / GROUND_STATE_FILE
    if not path.is_file():
        return
    from fmus.tracked_vehicle.terrain.ground_memory import GroundMemory
    from fmus.tracked_vehicle.terrain.rut_map import rut_map_png, rut_profiles, write_rut_profiles
    from fmus.tracked_vehicle.vehicle_data import load_vehicle

    summary.files["ground_state"] = str(path)
    try:
        memory = GroundMemory.load(path)
        summary.files["rut_map"] = str(rut_map_png(memory, out_dir / "rut_map.png"))
        columns = {c.rpartition(".")[2]: c for c in results.columns}
        if all(k in columns for k in ("x", "y", "yaw")):
            wheels = load_vehicle(scenario.vehicle.file or None).geometry.wheel_centre_chassis
            half = float(abs(wheels[:, 1]).max())  # track centre lines at ±half
            profiles = rut_profiles(memory, *(results[columns[k]] for k in ("x", "y", "yaw")),
                                    (half, -half))
            summary.files["rut_profiles"] = str(write_rut_profiles(
                profiles, out_dir / "rut_profiles.csv"))
    except (OSError, ValueError) as exc:
        summary.files["rut_map"] = f"not drawn: {exc}"


def _sample_period(component: Component) -> float:
    """Sample period of a discrete-time python-control component [s]; 0 otherwise."""
    stepper = getattr(component, "stepper", None)
    return float(getattr(stepper, "sample_period", 0.0) or 0.0)


def recorded_columns(scenario: Scenario, labels: Sequence[str]) -> list[str] | None:
    """The results columns for ``outputs.ports`` (None: all), matched to the master's labels.

    Columns are always ``component.port``; a scenario may write the bare port name when one
    component alone has it (:mod:`cosim.columns`).
    """
    wanted = scenario.outputs.ports
    if not wanted:
        return None
    found = []
    for port in wanted:
        column = columns.find(port, labels)
        if column is None:
            raise CosimError(
                f"outputs.ports: '{port}' is not an output of any component "
                f"(outputs: {', '.join(labels)})"
            )
        found.append(column)
    return list(dict.fromkeys(found))


def _before_first_step(result: Any) -> BaseException:
    """The error of a run that failed before it recorded anything, for the command line."""
    error = result.error
    if isinstance(error, CosimError | TrackedVehicleError):
        return error
    return CosimError(f"the run failed while starting, before the first macro step: {error}")


def _plots(scenario: Scenario, results: report.Results, out_dir: Path,
           summary: RunSummary) -> None:
    """Draw the requested plots; a plot that cannot be drawn is noted, never fatal."""
    plots = scenario.plots
    if not plots.enabled or results.time.size < 2:
        return
    drawn = report.plot_time_histories(results, list(plots.which), out_dir)
    if not drawn and not scenario.has_vehicle:  # another system: every output over time
        drawn = report.plot_outputs(results, out_dir)
    for path in drawn:
        summary.files[path.stem] = str(path)
    fft = plots.fft
    if fft.enabled:
        try:
            png, csv = report.plot_fft(
                results, out_dir, signal=fft.signal, band=tuple(fft.band),
                amplitude_range=tuple(fft.amplitude_range), window=fft.window,
                t_start=fft.t_start, t_end=fft.t_end,
            )
        except CosimError as exc:
            summary.files["fft"] = f"not drawn: {exc}"
        else:
            summary.files["fft"], summary.files["fft_data"] = str(png), str(csv)
    _pictures(scenario, out_dir, summary)


def _pictures(scenario: Scenario, out_dir: Path, summary: RunSummary) -> None:
    """The 3-D replay and the side-view animation from the vehicle's pose file."""
    plots = scenario.plots
    if not (plots.replay or plots.animation) or not scenario.has_vehicle:
        return
    from . import replay

    poses = out_dir / POSE_FILE
    if not poses.is_file():
        summary.files["replay"] = f"not drawn: the vehicle wrote no {POSE_FILE}"
        return
    summary.files["poses"] = str(poses)
    for wanted, key, write, name in (
            (plots.replay, "replay", replay.write_replay, replay.REPLAY_FILE),
            (plots.animation, "animation", replay.write_animation, replay.ANIMATION_FILE)):
        if not wanted:
            continue
        try:
            written = write(poses, out_dir / name)
        except (CosimError, TrackedVehicleError, OSError, ValueError) as exc:
            summary.files[key] = f"not drawn: {exc}"
        else:
            summary.files[key] = f"{written.path} ({written.note})"
