"""Observers: streamed CSV with a units side file, memory recorder, partial results."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cosim.master import Algorithm, CsvWriter, Master, MemoryRecorder, observers, read_csv


def test_csv_has_time_and_every_output_as_component_port_with_units_beside(make_fmu, tmp_path):
    k = 2.0
    dq = make_fmu("dahlquist", "dq", k=k, x0=1.0)
    stair = make_fmu("stair", period=10.0)
    out = tmp_path / "run" / "results.csv"
    Master([stair, dq], {"dq.u": "stair.y"}, Algorithm(step=0.1),
           [CsvWriter(out)]).run(1.0)
    lines = out.read_text().splitlines()
    assert lines[0] == "time,stair.y,dq.x"  # qualified although each port name is unique
    assert len(lines) == 1 + 11
    units = json.loads((tmp_path / "run" / "results.units.json").read_text())
    assert units == {"time": "s", "stair.y": "m/s", "dq.x": "m"}
    data = read_csv(out)
    assert np.allclose(data["x"], np.exp(-k * data["time"]), rtol=1e-13)  # repr round-trips


def test_columns_keep_their_names_when_another_component_shares_a_port_name(make_fmu):
    """The same column name with and without a second `y`; a bare name answers while it is
    unique and is refused, naming the candidates, once it is not."""
    from cosim.errors import CosimError

    one = MemoryRecorder()
    Master([make_fmu("stair", "a"), make_fmu("dahlquist", "dq")], {"dq.u": "a.y"},
           Algorithm(step=0.5), [one]).run(1.0)
    assert one.labels == ["a.y", "dq.x"]
    assert one["y"].tolist() == one["a.y"].tolist()
    a, b = make_fmu("stair", "a"), make_fmu("stair", "b", height=2.0)
    dq = make_fmu("dahlquist", "dq")
    rec = MemoryRecorder()
    Master([a, b, dq], {"dq.u": "a.y"}, Algorithm(step=0.5), [rec]).run(1.0)
    assert rec.labels == ["a.y", "b.y", "dq.x"]
    assert rec["b.y"].tolist() == [0.0, 0.0, 2.0]
    assert rec["x"].tolist() == rec["dq.x"].tolist()
    with pytest.raises(CosimError, match=r"'y' is recorded by several components \(a.y, b.y\)"):
        rec["y"]


def test_decimation_keeps_the_last_point_and_selection_picks_columns(make_fmu, tmp_path):
    dq = make_fmu("dahlquist", "dq")
    out = tmp_path / "results.csv"
    Master([dq], algorithm=Algorithm(step=0.1), observers=[CsvWriter(out, ["x"], every=4)],
           hold=["dq.u"]).run(1.0)
    data = read_csv(out)
    assert data["time"].tolist() == [0.0, 0.4, 0.8, 1.0]


def _peek_run(make_fmu, out):
    """Lines in the file at each recorded point, and the rows read back after the run."""
    seen = []

    class Peek:
        def start(self, labels, units, t0):
            pass

        def record(self, t, values):
            seen.append(len(out.read_text().splitlines()))

        def finish(self, result):
            pass

    dq = make_fmu("dahlquist", "dq")
    Master([dq], algorithm=Algorithm(step=0.1), observers=[CsvWriter(out), Peek()],
           hold=["dq.u"]).run(0.5)
    return seen, read_csv(out)


def test_rows_wait_at_most_the_flush_interval(make_fmu, tmp_path, monkeypatch):
    """Rows are buffered (a write and flush per 1 ms step cost tens of us, issue 14) and
    written within FLUSH_INTERVAL; with an interval of 0 each row is on disk at once."""
    monkeypatch.setattr(observers, "FLUSH_INTERVAL", 3600.0)
    seen, data = _peek_run(make_fmu, tmp_path / "held.csv")
    assert seen == [1] * 6  # the header only: every row waits in memory ...
    assert data["time"].size == 6  # ... and finish writes them all
    monkeypatch.setattr(observers, "FLUSH_INTERVAL", 0.0)
    seen, data = _peek_run(make_fmu, tmp_path / "at_once.csv")
    assert seen == [2, 3, 4, 5, 6, 7]  # header + every row written so far, before finish
    assert data["time"].size == 6


def test_read_csv_ignores_a_row_cut_off_mid_write(tmp_path):
    f = tmp_path / "results.csv"
    f.write_text("time,x\n0.0,1.0\n0.1,0.9\n0.2,0.8")
    data = read_csv(f)
    assert data["time"].tolist() == [0.0, 0.1]
    assert math.isclose(data["x"][-1], 0.9)


def test_failed_run_keeps_rows_up_to_the_failure_and_names_the_time(make_fmu, tmp_path):
    dq = make_fmu("dahlquist", "dq", fail_at=0.35)
    out = tmp_path / "results.csv"
    rec = MemoryRecorder()
    res = Master([dq], algorithm=Algorithm(step=0.1), observers=[CsvWriter(out), rec],
                 hold=["dq.u"]).run(1.0)
    assert res.status == "failed" and not res.ok
    assert math.isclose(res.failure_time, 0.4) and math.isclose(res.t_end, 0.3)
    assert "deliberate failure at t = 0.4 s" in str(res.error)
    assert read_csv(out)["time"].tolist() == rec.time.tolist()
    assert np.allclose(rec.time, [0.0, 0.1, 0.2, 0.3], rtol=0, atol=1e-15)
    assert rec.result is res  # observers were finished


@pytest.mark.parametrize(("columns", "every"), [(None, 1), (["b", "d"], 3)])
def test_rows_formatted_by_the_helper_process_equal_those_formatted_here(
        tmp_path, monkeypatch, columns, every):
    """The helper process (issue 14) writes the very text this process writes: shortest
    repr, -0.0, nan, inf, huge and tiny values, a selection, decimation."""
    rng = np.random.default_rng(7)
    labels, units = ["a", "b", "c", "d"], ["m", "s", "1", "N"]
    special = [0.0, -0.0, math.nan, math.inf, -math.inf, 1e16, 1e-5, 5.0, 0.1, 2.0**-1074,
               1.7976931348623157e308, 123456789.0]
    rows = [np.array(rng.choice(special, 4) if k % 7 == 0
                     else rng.normal(size=4) * 10.0 ** (k % 40 - 20)) for k in range(1500)]
    files = {}
    for name, background in (("here", False), ("helper", True)):
        monkeypatch.setattr(observers, "BACKGROUND", background)
        monkeypatch.setattr(observers, "BACKGROUND_AFTER", 0)
        writer = CsvWriter(tmp_path / f"{name}.csv", columns, every=every)
        writer.start(labels, units, 0.0)
        for k, row in enumerate(rows):
            writer.record(k * 1e-3, row)
            if k == 300:
                assert (writer._helper is not None) is background
        writer.finish(None)
        files[name] = (tmp_path / f"{name}.csv").read_bytes()
    assert files["here"].count(b"\n") == 1 + -(-len(rows) // every) + (
        (len(rows) - 1) % every != 0)
    assert files["helper"] == files["here"]


def test_without_a_python_executable_rows_are_formatted_here(tmp_path, monkeypatch):
    """A host whose ``sys.executable`` is not a Python (an embedding program) starts no
    helper; the file is the same."""
    import sys

    monkeypatch.setattr(observers, "BACKGROUND_AFTER", 0)
    monkeypatch.setattr(sys, "executable", "/usr/bin/env")
    writer = CsvWriter(tmp_path / "results.csv")
    writer.start(["a"], ["m"], 0.0)
    for k in range(300):
        writer.record(k * 0.1, np.array([k / 3.0]))
    assert writer._helper is None
    writer.finish(None)
    lines = (tmp_path / "results.csv").read_text().splitlines()
    assert len(lines) == 301 and lines[2] == f"{0.1!r},{1 / 3.0!r}"
