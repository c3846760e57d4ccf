"""Cost of recording body poses (FMU parameters pose_file, pose_rate), both fidelities.

What the FMU adapter does per communication step (fmus/tracked_vehicle/fmu/slave.py): off,
one attribute test; on, ``PoseRecorder.due`` and, when due, ``body_poses()`` and ``record``
(a chunk appended to the npz every 50 frames). Measured side by side in one process: blocks
of the same steps from the same start state, off and on alternating, best of the repeats.

    .venv/bin/python benchmarks/bench_pose_recording.py [sim_seconds] [repeats]

``chain`` measures what a user's run pays: ``cosim run`` of a shipped scenario (vehicle FMU,
power train, driver, master at 1 ms) with the FMU recording at 50 Hz (``[plots] replay``)
and without, alternating, comparing the steady stepping time (after the first macro step;
the pictures are drawn after the run and not counted):

    .venv/bin/python benchmarks/bench_pose_recording.py chain [sim_seconds] [repeats]

``pictures RUN_DIR`` times what a run pays after it for the files made from its poses:
``side_view.gif`` and ``replay.html`` written again from the run's ``poses.npz`` (process CPU
time, best of the repeats):

    .venv/bin/python benchmarks/bench_pose_recording.py pictures RUN_DIR [repeats]
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from fmus.tracked_vehicle.poses import PoseRecorder
from fmus.tracked_vehicle.vehicle import VehicleOptions, create_vehicle

DT = 1.0e-3  # the default scenario's macro step [s]
RATE = 50.0  # Hz
DRIVE = {"sprocket_torque_left": 3000.0, "sprocket_torque_right": 3000.0}


def _block(vehicle, start, n: int, recorder: PoseRecorder | None) -> float:
    vehicle.set_state(start)
    t0 = time.perf_counter()
    for _ in range(n):
        vehicle.step(DT, DRIVE)
        if recorder is not None and recorder.due(vehicle.time):
            recorder.record(vehicle.body_poses())
    if recorder is not None:
        recorder.close()
    return time.perf_counter() - t0


def _steady_wall(scenario_file: Path, sim: float, record: bool, out: Path) -> float:
    """Stepping wall time after the first macro step of a ``cosim run`` [s]."""
    from cosim.run import run
    from cosim.scenario import load_scenario

    flag = "true" if record else "false"
    scenario = load_scenario(scenario_file, [
        f"master.stop_time={sim}", "plots.enabled=false", "plots.fft.enabled=false",
        f"plots.replay={flag}", "plots.animation=false", f"plots.pose_rate={RATE}"])
    summary = run(scenario, out, progress=False)
    step = scenario.master.macro_step
    return (summary.stopped_at - step) / summary.real_time_factor


def chain(sim: float, repeats: int) -> None:
    """Recording cost through the whole chain, both fidelities (see the module)."""
    scenarios = Path(__file__).resolve().parents[1] / "scenarios"
    print(f"cosim run, {sim} s simulated, recording at {RATE:g} Hz or not, alternating, "
          f"best of {repeats}")
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("ditch_superelement", "ditch_detailed"):
            path = scenarios / f"{name}.toml"
            _steady_wall(path, 0.05, False, Path(tmp) / "warm")  # build, load, compile
            off, on = [], []
            for k in range(repeats):
                off.append(_steady_wall(path, sim, False, Path(tmp) / f"{name}_off_{k}"))
                on.append(_steady_wall(path, sim, True, Path(tmp) / f"{name}_on_{k}"))
            print(f"{name:>19}: off {min(off):.3f} s, on {min(on):.3f} s: "
                  f"+{100 * (min(on) / min(off) - 1):.2f} %")


def pictures(run_dir: Path, repeats: int) -> None:
    """CPU time of the side-view GIF and of the 3-D replay from a run's poses [s]."""
    from cosim.replay import write_animation, write_replay

    poses = run_dir / "poses.npz"
    with tempfile.TemporaryDirectory(prefix="bench_pictures_") as tmp:
        for name, write in (("side_view.gif", write_animation), ("replay.html", write_replay)):
            times = []
            for _ in range(repeats):
                t0 = time.process_time()
                written = write(poses, Path(tmp) / name)
                times.append(time.process_time() - t0)
            print(f"{name}: {min(times):.2f} s CPU (best of {repeats}; {written.note})")


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "pictures":
        pictures(Path(sys.argv[2]), int(sys.argv[3]) if len(sys.argv) > 3 else 2)
        return
    if len(sys.argv) > 1 and sys.argv[1] == "chain":
        chain(float(sys.argv[2]) if len(sys.argv) > 2 else 2.0,
              int(sys.argv[3]) if len(sys.argv) > 3 else 3)
        return
    sim = float(sys.argv[1]) if len(sys.argv) > 1 else 0.5
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    n = round(sim / DT)
    print(f"{sim} s simulated in {DT * 1e3:g} ms steps, recording at {RATE:g} Hz, "
          f"best of {repeats}")
    with tempfile.TemporaryDirectory() as tmp:
        for fidelity in ("detailed", "superelement"):
            vehicle = create_vehicle(VehicleOptions(fidelity=fidelity, soil="lete_sand",
                                                    initial_speed=5.0))
            start = vehicle.get_state()
            _block(vehicle, start, 20, None)  # compile
            vehicle.body_poses()
            off, on = [], []
            for k in range(repeats):
                off.append(_block(vehicle, start, n, None))
                rec = PoseRecorder(Path(tmp) / f"{fidelity}_{k}.npz", RATE, fidelity=fidelity,
                                   vehicle_file="", terrain_file="",
                                   n_links=vehicle.body_poses().n_links)
                on.append(_block(vehicle, start, n, rec))
            size = (Path(tmp) / f"{fidelity}_0.npz").stat().st_size
            print(f"{fidelity:>13}: off {min(off):.3f} s, on {min(on):.3f} s wall: "
                  f"+{100 * (min(on) / min(off) - 1):.2f} % ({size / 1e3:.0f} kB, "
                  f"{size / (sim * RATE + 1) / 1e3:.1f} kB a frame)")


if __name__ == "__main__":
    main()
