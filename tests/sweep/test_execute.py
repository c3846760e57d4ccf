"""Sweep execution on a Dask LocalCluster: failures and crashes are recorded, resume skips.

The crash test uses a fake run function that calls ``os._exit`` in its worker: the worker
dies (allowed-failures = 0: the task is not handed on), the nanny restarts the worker, the
run is run once more alone, dies again and is recorded ``crashed``; the other runs complete,
also one that the scheduler counted as killed with the dying worker.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from cosim.sweep import load_sweep, run_sweep
from cosim.sweep.execute import RECORD_FILE, RUNS_DIR

from . import fake_runs

REPO = Path(__file__).resolve().parents[2]
BASE = REPO / "scenarios" / "ditch_superelement.toml"


def _fake_sweep(tmp_path: Path) -> Path:
    # x rides on a real, harmless scenario key so that the expansion's schema check passes
    path = tmp_path / "fake.toml"
    path.write_text(f'''base = "{BASE}"
metrics = ["metrics.mean_speed", "final_state.speed", "results.speed.max@0.5",
           "metrics.not_there"]
[[axis]]
key = "vehicle.initial_yaw"
values = [1.0, 2.0, {fake_runs.RAISES_AT}, {fake_runs.CRASHES_AT}, 5.0, 6.0]
''')
    return path


def _rows(out: Path) -> dict[float, dict[str, str]]:
    with open(out / "summary.csv", newline="") as f:
        return {float(r["vehicle.initial_yaw"]): r for r in csv.DictReader(f)}


def test_failed_and_crashed_runs_are_recorded_and_the_rest_completes(tmp_path):
    spec = load_sweep(_fake_sweep(tmp_path))
    out = tmp_path / "out"
    result = run_sweep(spec, out, workers=2, run_function=fake_runs.by_yaw, progress=False)
    status = {r.parameters["vehicle.initial_yaw"]: r for r in result.records}
    assert status[fake_runs.RAISES_AT].status == "failed"
    assert "ValueError: x = 3.0 is not allowed here" in status[fake_runs.RAISES_AT].error
    assert status[fake_runs.CRASHES_AT].status == "crashed"
    assert "worker process died" in status[fake_runs.CRASHES_AT].error
    assert "died again when run alone" in status[fake_runs.CRASHES_AT].error
    ok = [x for x, r in status.items() if r.status == "ok"]
    assert sorted(ok) == [1.0, 2.0, 5.0, 6.0]
    rows = _rows(out)
    assert len(rows) == 6
    for x in ok:
        assert float(rows[x]["metrics.mean_speed"]) == 2.0 * x
        assert float(rows[x]["final_state.speed"]) == x + 1.0
        assert float(rows[x]["results.speed.max@0.5"]) == pytest.approx(10 * x)
        assert rows[x]["metrics.not_there"] == ""  # missing metric: empty, run still ok
        assert rows[x]["status"] == "ok" and rows[x]["error"] == ""
    assert rows[fake_runs.CRASHES_AT]["status"] == "crashed"
    assert (out / "summary.parquet").exists()
    record = json.loads((Path(status[fake_runs.CRASHES_AT].out_dir) / RECORD_FILE).read_text())
    assert record["status"] == "crashed"

    # resume: nothing to do, no cluster started, same table
    again = run_sweep(spec, out, run_function=fake_runs.by_yaw, progress=False)
    assert (again.skipped, again.executed) == (6, 0)
    assert _rows(out) == rows

    # a finished folder removed: only that run is done again
    (out / RUNS_DIR / status[1.0].run_id / RECORD_FILE).unlink()
    third = run_sweep(spec, out, workers=1, run_function=fake_runs.by_yaw, progress=False)
    assert (third.skipped, third.executed) == (5, 1)
    assert _rows(out)[1.0]["status"] == "ok"

    # retry_failed: the failed and crashed points only, with the same outcome
    retry = run_sweep(spec, out, workers=2, run_function=fake_runs.by_yaw,
                      retry_failed=True, progress=False)
    assert (retry.skipped, retry.executed) == (4, 2)
    assert retry.count("crashed") == 1 and retry.count("failed") == 1
