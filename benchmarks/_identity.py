"""The identity probes' comparison: two saved probe runs, array for array, bit for bit."""

from __future__ import annotations

import sys
from collections.abc import Callable

import numpy as np


def compare(a: str, b: str) -> bool:
    """Print every array of ``a`` that differs from ``b``; True if all are equal."""
    left, right = np.load(a), np.load(b)
    if set(left.files) != set(right.files):
        print("different arrays:", sorted(set(left.files) ^ set(right.files)))
        return False
    same = True
    for k in sorted(left.files):
        x, y = left[k], right[k]
        if x.shape != y.shape:
            print(f"{k}: shapes {x.shape} and {y.shape}")
            same = False
        elif not np.array_equal(x, y):
            same = False
            if x.dtype.kind == "f":
                rel = float(np.max(np.abs(x - y) / np.maximum(np.abs(y), 1e-300)))
                print(f"{k}: largest relative difference {rel:.3g}")
            else:
                print(f"{k}: {int(np.sum(x != y))} elements differ")
    print(f"{'all equal' if same else 'DIFFERENT'}: {len(left.files)} arrays")
    return same



def main(run: Callable[[str], None], usage: str) -> None:
    """A probe's command line: ``OUT.npz`` runs it, ``--compare A.npz B.npz`` compares two
    runs (exit 1 when an array differs)."""
    if len(sys.argv) == 4 and sys.argv[1] == "--compare":
        sys.exit(0 if compare(sys.argv[2], sys.argv[3]) else 1)
    if len(sys.argv) != 2:
        sys.exit(usage)
    run(sys.argv[1])
