"""Super-element kernel speed: this checkout against an earlier commit, stepped in turn.

The earlier commit (default: d64b4bd, the last one with the single 542-line ``tree_step``)
is exported with ``git archive`` into a cache folder under the system temp directory (its
numba cache lives there too, so only the first run compiles it). Each tree runs in its own
long-lived child process: create the super-element vehicle (LETE sand, 5 m/s, settled), step
0.05 s to warm up, then wait. The parent then asks the children in turn, ``--blocks`` times,
to run ``--block`` simulated seconds of a straight run with constant torque at dt = 0.01 s
(``--dt``; 1e-3 s is one internal step per call, where the call's own cost shows) and to
report that block's process CPU time. Each round of blocks sees the same machine load and
the same simulated state in every child (same start, same inputs), so the ratio of two
children's CPU times per round is the fair figure; the table shows, per child, the median
real-time factor and µs per internal step, and per comparison the median ratio over the
rounds with its quartiles and range.

Like with like, in two ways:

- d64b4bd has no ground memory (issue 12 came later), so this checkout runs with the paper's
  per-contact ground (``--shear-memory per_contact``, the default here), the same work per
  step as the earlier kernel; ``--shear-memory soil`` times the default ground with memory
  against it instead (that cost is issue 12's, measured by ``bench_fidelities.py``);
- d64b4bd's lower run has 24 ground points (2 per end span, no end-wheel wrap, rigid chords
  between the wheels); this checkout's default has 126 (issue 15: 8 per end span, wrap
  points, rim points, and Wong's NTVPM belt: a pressed link under each wheel, strings between
  them). The layout is data (``data/superelement.toml``, ``[lower_run]``: the point counts
  and ``belt_between_wheels``), so a third child, the like-with-like row, runs this checkout
  with d64b4bd's lower run: rigid chords between the wheels, 2 points a gap and 2 per end
  span, no wraps, no rims (24 points, the same work as d64b4bd's). The default's row is this
  checkout's own cost, the belt's and the points' included.

    .venv/bin/python benchmarks/bench_superelement_kernel.py [--block 4] [--blocks 30]
        [--dt 0.01] [--before d64b4bd] [--shear-memory per_contact] [--no-old-layout]
        [--also TREE ...] [--values]

The model's own cost a macro step as the vehicle FMU sees it (one internal step a call, the
output vector, the ground memory), against main::

    .venv/bin/python benchmarks/bench_superelement_kernel.py --before main --dt 1e-3 \
        --shear-memory soil --values --no-old-layout --block 1 --blocks 20
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DT = 0.01  # communication step [s]
INPUTS = {"sprocket_torque_left": 400.0, "sprocket_torque_right": 400.0,
          "brake_torque_left": 0.0, "brake_torque_right": 0.0, "drawbar_force": 0.0}
BASELINE = "d64b4bd"
OLD_LAYOUT = {"belt_between_wheels": "rigid_chord", "points_per_wheel_gap": 2,
              "points_per_end_span": 2, "points_per_end_wheel_arc": 0, "points_per_wheel_arc": 0}
"""d64b4bd's lower run (its data file: rigid chords, 2 points a gap and per end span, no
wrap)."""
LIKE_WITH_LIKE = "like with like (d64b4bd layout)"
"""The label of the child that runs this checkout with :data:`OLD_LAYOUT`."""


def create(shear_memory: str, parameters_file: str | None):
    """The vehicle of the tree at ``sys.path[0]`` (keywords before the face of issue 18)."""
    import dataclasses

    from fmus.tracked_vehicle.superelement import create_superelement

    try:  # the vehicle face (issue 18) and after
        from fmus.tracked_vehicle.options import VehicleOptions
    except ImportError:  # before it: keywords
        return create_superelement(soil="lete_sand", initial_speed=5.0)
    ground = ({"shear_memory": shear_memory} if "shear_memory" in
              {f.name for f in dataclasses.fields(VehicleOptions)} else {})
    options = VehicleOptions(fidelity="superelement", soil="lete_sand", initial_speed=5.0,
                             **ground)
    if parameters_file is None:
        return create_superelement(options)
    return create_superelement(options, parameters_file=parameters_file)


def ground_points(veh) -> int:
    """Ground points of the lower run (private fields: they moved between the trees)."""
    model = getattr(veh, "_model", None)
    return int(model.gp_side.shape[0] if model is not None else veh._ground_points.shape[0])


def serve(dt: float, shear_memory: str, parameters_file: str | None,
          values: bool = False) -> None:
    """A child: build, warm up, then run one block per request line (simulated seconds) and
    answer with its CPU time as JSON, until stdin closes. ``values``: step with
    ``step_values`` (the output vector, what the vehicle FMU calls) instead of ``step``."""
    veh = create(shear_memory, parameters_file)
    veh.step(0.05, INPUTS)  # compiled (cache), first step done
    n_internal = math.ceil(dt / veh.internal_step - 1e-9)
    points = ground_points(veh)
    print(json.dumps({"ready": True, "points": points, "h": veh.internal_step}), flush=True)
    speed = veh.output_names.index("speed")
    for line in sys.stdin:
        n = round(float(line) / dt)
        c0 = time.process_time()
        if values:
            for _ in range(n):
                v = veh.step_values(dt, INPUTS)
            v_end = float(v[speed])
        else:
            for _ in range(n):
                out = veh.step(dt, INPUTS)
            v_end = out["speed"]
        cpu = time.process_time() - c0
        print(json.dumps({"cpu": cpu, "sim": n * dt, "steps": n * n_internal,
                          "speed": v_end}), flush=True)


def export(rev: str) -> Path:
    """The ``fmus`` package at ``rev``, extracted once into a temp folder; its root."""
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short=12", rev], check=True,
                         capture_output=True, text=True).stdout.strip()
    dest = Path(tempfile.gettempdir()) / f"superelement-baseline-{sha}"
    if not (dest / "fmus").is_dir():
        blob = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", sha, "fmus"],
                              check=True, capture_output=True).stdout
        dest.mkdir(parents=True, exist_ok=True)
        with tarfile.open(fileobj=BytesIO(blob)) as tar:
            tar.extractall(dest, filter="data")
    return dest


def old_layout_file(folder: Path) -> Path:
    """This checkout's ``superelement.toml`` with d64b4bd's lower-run layout, in ``folder``."""
    text = (ROOT / "fmus" / "tracked_vehicle" / "data" / "superelement.toml").read_text()
    for key, value in OLD_LAYOUT.items():
        text, found = re.subn(rf"(?m)^{key} = .+$", f"{key} = {json.dumps(value)}", text)
        if found != 1:
            raise SystemExit(f"superelement.toml: no single '{key} = <value>' line to replace")
    path = folder / "superelement_d64b4bd_layout.toml"
    path.write_text(text)
    return path


class Child:
    """One long-lived child process on one tree, stepped a block at a time."""

    def __init__(self, name: str, root: Path, dt: float, shear_memory: str,
                 parameters_file: Path | None = None, values: bool = False) -> None:
        args = [sys.executable, __file__, "--serve", "--dt", str(dt),
                "--shear-memory", shear_memory, *(["--values"] if values else [])]
        if parameters_file is not None:
            args += ["--parameters-file", str(parameters_file)]
        self.name = name
        self.proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     text=True, env=dict(os.environ, PYTHONPATH=str(root)),
                                     cwd=root)
        ready = self._read()
        self.points, self.h = ready["points"], ready["h"]
        self.blocks: list[dict[str, float]] = []

    def _read(self) -> dict:
        line = self.proc.stdout.readline()
        if not line:
            raise SystemExit(f"{self.name}: the child process ended (exit code "
                             f"{self.proc.wait()})")
        return json.loads(line)

    def block(self, seconds: float) -> dict[str, float]:
        self.proc.stdin.write(f"{seconds}\n")
        self.proc.stdin.flush()
        report = self._read()
        self.blocks.append(report)
        return report

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def quartiles(values: list[float]) -> tuple[float, float, float]:
    """First quartile, median, third quartile."""
    q = statistics.quantiles(values, n=4, method="inclusive") if len(values) > 1 else values * 3
    return q[0], q[1], q[2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--block", type=float, default=4.0,
                        help="simulated seconds per block")
    parser.add_argument("--blocks", type=int, default=30, help="rounds of blocks")
    parser.add_argument("--before", default=BASELINE, help="git revision to compare against")
    parser.add_argument("--dt", type=float, default=DT,
                        help="communication step [s] (1e-3: one internal step per call)")
    parser.add_argument("--shear-memory", default="per_contact", choices=("per_contact", "soil"),
                        help="this checkout's ground (the earlier tree has no memory)")
    parser.add_argument("--also", type=Path, nargs="*", default=[],
                        help="more trees (folders holding an fmus package) to step beside")
    parser.add_argument("--no-old-layout", action="store_true",
                        help="skip this checkout with the earlier lower-run layout")
    parser.add_argument("--values", action="store_true",
                        help="step with step_values (the output vector the vehicle FMU "
                        "takes) instead of step (the dict)")
    parser.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--parameters-file", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.serve:
        serve(args.dt, args.shear_memory, args.parameters_file, args.values)
        return
    with tempfile.TemporaryDirectory() as tmp:
        run(args, Path(tmp))


def run(args: argparse.Namespace, tmp: Path) -> None:
    """Start the children (one at a time: compiling), step them in turn, print the table."""
    v = args.values
    children = [Child(f"before ({args.before})", export(args.before), args.dt,
                      args.shear_memory, values=v),
                Child("after (this checkout)", ROOT, args.dt, args.shear_memory, values=v)]
    if not args.no_old_layout:
        children.append(Child(LIKE_WITH_LIKE, ROOT, args.dt, args.shear_memory,
                              old_layout_file(tmp), values=v))
    for tree in args.also:
        children.append(Child(tree.resolve().name[-34:], tree.resolve(), args.dt,
                              args.shear_memory, values=v))
    load = os.getloadavg()[0]
    try:
        for r in range(args.blocks):  # the order turns each round (no child always first)
            for c in children[r % len(children):] + children[:r % len(children)]:
                c.block(args.block)
    finally:
        for c in children:
            c.close()
    print(f"super-element, straight run on LETE sand from 5 m/s, {args.blocks} rounds of "
          f"{args.block:g} s simulated per child, dt = {args.dt:g} s, children stepped in "
          f"turn, {'step_values' if v else 'step'}; this checkout with shear_memory = "
          f"{args.shear_memory!r} (d64b4bd has no ground memory); load average {load:.1f} "
          f"to {os.getloadavg()[0]:.1f}")
    print(f"{'':34s}{'points':>7s}{'h [ms]':>8s}{'RTF cpu median':>16s}{'range':>16s}"
          f"{'us/step':>10s}{'v end':>9s}")
    for c in children:
        rtf = sorted(b["sim"] / b["cpu"] for b in c.blocks)
        us = statistics.median(b["cpu"] / b["steps"] * 1e6 for b in c.blocks)
        print(f"{c.name:34s}{c.points:7d}{1e3 * c.h:8.3f}{statistics.median(rtf):16.1f}"
              f"{f'{rtf[0]:.1f}-{rtf[-1]:.1f}':>16s}{us:10.2f}{c.blocks[-1]['speed']:9.4f}")
    before = children[0]
    print("speed ratio per round (before's CPU time / the other's; > 1: faster than before):")
    for c in children[1:]:
        ratios = sorted(b0["cpu"] / b1["cpu"] for b0, b1 in zip(before.blocks, c.blocks,
                                                                strict=True))
        q1, med, q3 = quartiles(ratios)
        print(f"  {c.name:34s} median {med:.3f}  quartiles {q1:.3f}-{q3:.3f}  range "
              f"{ratios[0]:.3f}-{ratios[-1]:.3f}")


if __name__ == "__main__":
    main()
