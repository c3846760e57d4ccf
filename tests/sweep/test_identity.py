"""Sweep identity: a run's id is its resolved scenario and the content of the files it reads.

Resuming after a change to the sweep's ``set``, to the base scenario or to a terrain file
that some runs read re-runs exactly the affected points; failed runs carry no metrics; the
run count is known and capped before any run is made.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from cosim.errors import ScenarioError
from cosim.sweep import count_runs, expand, load_sweep, run_sweep

from . import fake_runs

BASE = """
[vehicle]
fidelity = "superelement"
[driver.speed]
points = [[0.0, 1.0]]
[master]
stop_time = 0.5
"""

DITCH = 'kind = "ditch"\nstart = 6.0\nlength = 5.0\ndepth = {depth}\n'


def _sweep(tmp_path: Path, set_: str = "master.stop_time=0.4") -> Path:
    """Two terrain files x two yaw values (yaw: the fake run's x)."""
    for name, text in (("base.toml", BASE), ("a.toml", DITCH.format(depth=0.2)),
                       ("b.toml", DITCH.format(depth=0.3))):
        if not (tmp_path / name).exists():  # the tests change these files themselves
            (tmp_path / name).write_text(text)
    path = tmp_path / "sweep.toml"
    path.write_text(f"""base = "base.toml"
set = ["{set_}"]
metrics = ["metrics.mean_speed"]
[[axis]]
key = "terrain.file"
values = ["{tmp_path / 'a.toml'}", "{tmp_path / 'b.toml'}"]
[[axis]]
key = "vehicle.initial_yaw"
values = [1.0, 2.0]
""")
    return path


def _ids(path: Path) -> dict[tuple[str, float], str]:
    return {(Path(r.parameters["terrain.file"]).name, r.parameters["vehicle.initial_yaw"]):
            r.run_id for r in expand(load_sweep(path), check=False)}


def test_ids_follow_set_base_and_file_content_not_file_times(tmp_path):
    first = _ids(_sweep(tmp_path))
    assert _ids(_sweep(tmp_path)) == first  # stable
    (tmp_path / "a.toml").touch()  # a new time stamp, the same content: the same runs
    assert _ids(_sweep(tmp_path)) == first
    (tmp_path / "a.toml").write_text(DITCH.format(depth=0.25))
    changed = _ids(_sweep(tmp_path))
    assert {k for k in first if changed[k] != first[k]} == {("a.toml", 1.0), ("a.toml", 2.0)}


@pytest.fixture(scope="module")
def scheduler():
    """One local Dask cluster for the module's sweeps (each would start its own)."""
    from cosim.sweep.execute import _local_cluster

    cluster = _local_cluster(1)
    yield cluster.scheduler_address
    cluster.close()


def test_resume_reruns_exactly_what_changed(tmp_path, scheduler):
    out = tmp_path / "out"

    def sweep(set_: str = "master.stop_time=0.4"):
        spec = load_sweep(_sweep(tmp_path, set_))
        return run_sweep(spec, out, scheduler=scheduler, run_function=fake_runs.by_yaw,
                         progress=False)

    first = sweep()
    assert (first.skipped, first.executed, first.count("ok")) == (0, 4, 4)
    assert (sweep().skipped, sweep().executed) == (4, 0)
    # the sweep's set changed: every point is another scenario
    assert (sweep("master.stop_time=0.45").executed) == 4
    # a base value the set replaces changed: the resolved scenarios are the same
    (tmp_path / "base.toml").write_text(BASE.replace("stop_time = 0.5", "stop_time = 0.6"))
    assert sweep("master.stop_time=0.45").executed == 0
    # the base scenario changed where it counts: every point again
    (tmp_path / "base.toml").write_text(BASE.replace("[[0.0, 1.0]]", "[[0.0, 1.5]]"))
    assert sweep("master.stop_time=0.45").executed == 4
    # one terrain file changed: the two points that read it
    (tmp_path / "b.toml").write_text(DITCH.format(depth=0.35))
    again = sweep("master.stop_time=0.45")
    assert (again.skipped, again.executed) == (2, 2)
    rerun = {r.parameters["terrain.file"] for r in again.records}
    assert {Path(f).name for f in rerun} == {"a.toml", "b.toml"}


def test_failed_runs_carry_no_metrics(tmp_path, scheduler):
    path = tmp_path / "fail.toml"
    (tmp_path / "base.toml").write_text(BASE)
    path.write_text(f"""base = "base.toml"
metrics = ["metrics.mean_speed"]
[[axis]]
key = "vehicle.initial_yaw"
values = [1.0, {fake_runs.RAISES_AT}]
""")
    result = run_sweep(load_sweep(path), tmp_path / "out", scheduler=scheduler,
                       run_function=fake_runs.by_yaw_writing_then_raising, progress=False)
    records = {r.parameters["vehicle.initial_yaw"]: r for r in result.records}
    assert records[1.0].status == "ok" and records[1.0].metrics["metrics.mean_speed"] == 2.0
    failed = records[fake_runs.RAISES_AT]
    assert failed.status == "failed"
    assert math.isnan(failed.metrics["metrics.mean_speed"])  # its summary.json was written


def test_run_count_is_capped_before_any_run_is_made(tmp_path):
    (tmp_path / "base.toml").write_text(BASE)
    path = tmp_path / "big.toml"
    axes = "".join(f'[[axis]]\nkey = "{key}"\nlinspace = [0.0, 1.0, 100]\n'
                   for key in ("vehicle.initial_yaw", "vehicle.initial_speed",
                               "vehicle.initial_position.0"))
    path.write_text(f'base = "base.toml"\n{axes}')
    spec = load_sweep(path)
    assert count_runs(spec) == 1_000_000
    with pytest.raises(ScenarioError, match="--max-runs 1000000"):
        expand(spec)


def test_local_workers_keep_their_core_for_the_run(scheduler):
    """The statistical profiler (a stack sample every 10 ms) and the fast monitors took
    3-4 % of a worker's core from the run; the local cluster starts its workers without
    them."""
    from distributed import Client

    def worker_settings() -> tuple:
        import dask

        get = dask.config.get
        return (get("distributed.worker.profile.enabled"),
                dask.utils.parse_timedelta(get("distributed.admin.tick.interval")),
                dask.utils.parse_timedelta(get("distributed.worker.memory.monitor-interval")))

    with Client(scheduler) as client:
        (settings,) = client.run(worker_settings).values()
    assert settings[0] is False
    assert settings[1] >= 1.0 and settings[2] >= 1.0
