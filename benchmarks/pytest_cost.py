"""A pytest plugin that writes what each test costs: wall time and CPU time, its own and its
children's.

Load it with ``-p benchmarks.pytest_cost`` from the repository folder and name the output
with ``--cost-out FILE`` (JSON lines, one per test phase; each xdist worker appends its
own lines). ``python benchmarks/pytest_cost.py FILE`` prints the heaviest tests and files.

CPU time of subprocesses (FMU hosts, Chromium, command-line runs) is counted once they are
reaped (``RUSAGE_CHILDREN``), which ``subprocess.run`` does before it returns. On a shared
machine CPU time is the figure to compare: wall time grows with the load.
"""

from __future__ import annotations

import json
import os
import resource
import sys
import time
from collections import defaultdict
from pathlib import Path

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--cost-out", default=None, help="JSON-lines file of per-test costs")


def _cpu() -> tuple[float, float]:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime, kids.ru_utime + kids.ru_stime


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None):
    out = item.config.getoption("--cost-out")
    if not out:
        yield
        return
    wall0, (own0, kids0) = time.perf_counter(), _cpu()
    yield
    wall1, (own1, kids1) = time.perf_counter(), _cpu()
    record = {"test": item.nodeid, "wall": wall1 - wall0, "cpu": own1 - own0,
              "cpu_children": kids1 - kids0,
              "worker": os.environ.get("PYTEST_XDIST_WORKER", "main")}
    with open(out, "a") as f:
        f.write(json.dumps(record) + "\n")


def summary(path: Path, top: int = 40) -> None:
    """Print the heaviest tests and files of a cost file."""
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    for r in rows:
        r["total"] = r["cpu"] + r["cpu_children"]
    cpu = sum(r["total"] for r in rows)
    print(f"{len(rows)} tests, CPU {cpu:.0f} s (own {sum(r['cpu'] for r in rows):.0f} s, "
          f"children {sum(r['cpu_children'] for r in rows):.0f} s), "
          f"sum of walls {sum(r['wall'] for r in rows):.0f} s")
    print(f"\nheaviest {top} tests (CPU incl. children, wall):")
    for r in sorted(rows, key=lambda r: -r["total"])[:top]:
        print(f"{r['total']:8.1f} {r['wall']:8.1f}  {r['test']}")
    files: dict[str, list[float]] = defaultdict(lambda: [0.0, 0.0, 0])
    for r in rows:
        f = files[r["test"].split("::")[0]]
        f[0] += r["total"]
        f[1] += r["wall"]
        f[2] += 1
    print(f"\nheaviest {top} files (CPU, wall, tests):")
    for name, (c, w, n) in sorted(files.items(), key=lambda kv: -kv[1][0])[:top]:
        print(f"{c:8.1f} {w:8.1f} {n:5d}  {name}")


if __name__ == "__main__":
    summary(Path(sys.argv[1]), int(sys.argv[2]) if len(sys.argv) > 2 else 40)
