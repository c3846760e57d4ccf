"""Every registered power train's Python pass, and its compiled pass where it has one, over
6000 samples of varied inputs (driving, rest, reverse, a pivot at rest, random jumps): save
their outputs and states, or compare two saved runs bit for bit (a check that a change to the
blocks' laws or the pass left every number as it was).

    python benchmarks/powertrain_identity_probe.py OUT.npz
    python benchmarks/powertrain_identity_probe.py --compare A.npz B.npz
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "powertrain"))


def drive(k: int, rng: np.random.Generator, n: int) -> np.ndarray:
    """The ``n`` inputs at sample ``k`` (speed, reference, sprocket speeds, steer first)."""
    if k % 700 < 300:
        base = [10.0, 15.0, 40.0, 40.0, 0.1]
    elif k % 700 < 400:
        base = [0.0, 0.0, 0.0, 0.0, 0.0]
    elif k % 700 < 450:
        base = [-2.0, -3.0, -30.0, -30.0, 0.0]
    elif k % 700 < 500:
        base = [0.01, 0.0, 0.0, 0.0, 0.9]
    else:
        base = [rng.uniform(-2, 20), rng.uniform(-3, 25), rng.uniform(-5, 80),
                rng.uniform(-5, 80), rng.uniform(-1, 1)]
    return np.array((base + [0.0] * n)[:n])


def _run_one(name: str) -> dict[str, np.ndarray]:
    """Outputs and states of power train ``name``, each pass it has."""
    from pt_vehicle import load

    from powertrain.stepper import IOSystemStepper

    out = {}
    for tag, compiled in (("py", False), ("nb", True)):
        st = IOSystemStepper(load(name), compiled=compiled)
        if compiled and not st.compiled:
            continue
        rng = np.random.default_rng(11)
        n_in = len(st.input_names) if hasattr(st, "input_names") else 5
        ys, xs = [], []
        for k in range(6000):
            u = drive(k, rng, n_in)
            ys.append(np.array(st.outputs(k * 1e-3, u), dtype=float))
            st.advance(k * 1e-3, 1e-3, u)
            xs.append(np.array(st.state, dtype=float))
        out[f"{name}/{tag}/y"] = np.array(ys)
        out[f"{name}/{tag}/x"] = np.array(xs)
    return out


def run(out: str) -> None:
    """Every registered power train, saved to ``out`` (.npz)."""
    from powertrain import registry

    arrays: dict[str, np.ndarray] = {}
    for name in registry.known_names():
        arrays.update(_run_one(name))
    np.savez(out, **arrays)
    print(sorted(arrays))


if __name__ == "__main__":
    from _identity import main

    main(run, __doc__)
