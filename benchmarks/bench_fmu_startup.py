"""Time from loading an FMU to the end of its first step, cold and warm numba cache.

An FMU is unpacked to a new temporary folder at each load; our FMUs import their packages
from a content-addressed stable folder (fmus/fmi_support/stable_cache.py), so numba's disk
cache is found again at the next load. "cold" uses an empty cache folder (the first load
after a build, as in a third-party tool on a new machine): the vehicle FMU then loads the
kernels it ships compiled (fmus/fmi_support/compiled.py); "cold, compiling" is the same FMU
with its compiled kernels removed, which is what every first load cost before; "warm" loads
the same FMU again in a new process.

usage: python benchmarks/bench_fmu_startup.py [--skip-vehicle] [--settle]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DRIVER = ROOT / "tests" / "fmu" / "fmu_driver.py"


def startup(fmu: Path, cache: Path, params: dict) -> float:
    env = dict(os.environ, TRACKED_COSIM_FMU_CACHE=str(cache))
    args = {"fmu": str(fmu), "inputs": {}, "outputs": [], "step": 0.01, "n": 1,
            "params": params}
    res = subprocess.run([sys.executable, str(DRIVER), "startup", json.dumps(args)],
                         capture_output=True, text=True, env=env, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])["seconds"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-vehicle", action="store_true")
    ap.add_argument("--settle", action="store_true",
                    help="vehicle settles to static equilibrium (default: off, to time "
                         "loading and compiling alone)")
    opts = ap.parse_args()
    sys.path.insert(0, str(ROOT))
    from cosim.export.powertrain_fmu import build_powertrain_fmu
    from cosim.sprocket import vehicle_sprocket_radius
    from fmus.tracked_vehicle.fmu import build_fmu

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        # the power train's final drive is chosen for the sprocket it drives: a host tells it
        # the radius, here the built-in M113's
        cases = [("PowertrainM113", build_powertrain_fmu("m113", tmp),
                  {"sprocket_radius": vehicle_sprocket_radius("")})]
        if not opts.skip_vehicle:
            vehicle = build_fmu(tmp)
            for fid in ("detailed", "superelement"):
                cases.append((f"Vehicle {fid}", vehicle, {"settle": opts.settle,
                                                          "fidelity": fid}))
            bare = _without_compiled_kernels(vehicle, tmp / "bare")
        print(f"{'FMU':<22} {'cold [s]':>9} {'warm [s]':>9} {'warm 2 [s]':>10} "
              f"{'cold, compiling [s]':>20}")
        for name, fmu, params in cases:
            cache = tmp / f"cache_{name.replace(' ', '_')}"
            cold = startup(fmu, cache, params)
            warm = startup(fmu, cache, params)
            warm2 = startup(fmu, cache, params)
            compiling = (startup(bare, tmp / f"cache_bare_{name.replace(' ', '_')}", params)
                         if name.startswith("Vehicle") else float("nan"))
            print(f"{name:<22} {cold:9.2f} {warm:9.2f} {warm2:10.2f} {compiling:20.2f}")


def _without_compiled_kernels(fmu: Path, folder: Path) -> Path:
    """A copy of ``fmu`` without its shipped compiled code (as before kernels shipped)."""
    import zipfile

    folder.mkdir()
    out = folder / fmu.name
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zo:
        for item in zin.infolist():
            if not item.filename.endswith((".nbc", ".nbi")):
                zo.writestr(item, zin.read(item.filename))
    return out


if __name__ == "__main__":
    main()
