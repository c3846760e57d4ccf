"""Observers: what the master calls at every accepted communication point.

The master calls ``start`` once (column labels and units, in the order of the value vector),
``record`` after every accepted macro step (and at ``t0``), and ``finish`` exactly once at
the end, whether the run completed, was interrupted or failed.

Results on disk (:class:`CsvWriter`)
------------------------------------
``results.csv``: one header line, ``time`` then every recorded output as ``component.port``
(always, :mod:`cosim.columns`; readers find a bare port name when it is unique), one row per
recorded point, written out in whole rows at least every :data:`FLUSH_INTERVAL` of wall time
(and at the end). Units go to a side file ``results.units.json``
(``{"time": "s", "vehicle.speed": "m/s", ...}``) so the CSV keeps the single header line every tool
reads. String outputs, which are not numbers, go to ``results.strings.csv`` beside it (same
times, CSV-quoted text), written only when the system has String outputs; Integer, Boolean and
Enumeration outputs are numbers in ``results.csv``. A run that is interrupted or fails leaves
every row computed up to that point (``finish`` writes the rest); one killed outright leaves a
readable file of whole rows up to at most :data:`FLUSH_INTERVAL` before it died (the kernel
keeps what was written even if the process dies). Rows are buffered because a write and a
flush per 1 ms macro step cost tens of µs (issue 14, ``benchmarks/bench_ditch.py``). After
the first :data:`BACKGROUND_AFTER` rows of a run, a helper process formats the numeric rows
(:data:`BACKGROUND`): this process hands it each row's doubles, the helper appends exactly the
text this process would have written and flushes at least as often; ``finish`` waits for it.
A host killed outright closes the pipe, and the helper writes every whole row it got.

Every observer lives here: :class:`CsvWriter`, :class:`MemoryRecorder`, :class:`LastValues`
(final state and step timing for the run summary) and :class:`ProgressBar` (the terminal).
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .. import columns
from ..errors import CosimError
from .result import RunResult


@runtime_checkable
class Observer(Protocol):
    """What the master calls; implement all three."""

    def start(self, labels: Sequence[str], units: Sequence[str], t0: float) -> None:
        """Before the first point: labels and units of the values ``record`` will get."""

    def record(self, t: float, values: np.ndarray) -> None:
        """One accepted communication point: time [s] and all output values (SI)."""

    def finish(self, result: RunResult) -> None:
        """After the last point, in every case (completed, interrupted, failed)."""


class _Selection:
    """Which labels an observer keeps (all by default), as an index array."""

    def __init__(self, columns: Sequence[str] | None) -> None:
        self.columns = None if columns is None else list(columns)
        self.index: np.ndarray | None = None

    def bind(self, labels: Sequence[str]) -> list[str]:
        if self.columns is None:
            self.index = None
            return list(labels)
        from ..errors import WiringError

        try:
            found = [columns.find(c, labels) for c in self.columns]
        except CosimError as exc:
            raise WiringError(str(exc)) from None
        missing = [c for c, f in zip(self.columns, found, strict=True) if f is None]
        if missing:
            raise WiringError(
                f"recorded port(s) {missing} are not outputs of any component "
                f"(outputs: {', '.join(labels)})"
            )
        self.index = np.array([list(labels).index(f) for f in found], dtype=np.intp)
        return [str(f) for f in found]

    def pick(self, values: np.ndarray) -> np.ndarray:
        return values if self.index is None else values[self.index]


FLUSH_INTERVAL = 0.2
"""Longest wall time a recorded row waits in memory before it is written and flushed [s]."""

BACKGROUND = True
"""Format the numeric rows of a long run in a helper process (issue 14). The text of a row
(``repr`` of ~100 doubles, the shortest text that reads back to the same double) costs
50-75 µs, as much as the rest of the master; the helper gets the rows as raw doubles and
writes exactly the text this process would. Off: every row formatted here."""

BACKGROUND_AFTER = 200
"""Rows formatted in this process before the helper starts (a short run, a test, pays no
process start)."""

_BLOCK_BYTES = 32768
"""Rows buffered as doubles before they go to the helper (or at the flush interval): about
this many bytes, half a default pipe buffer, so that handing them over does not wait for the
helper."""

# The helper: standard library only (started with -I -S: no site, no environment). It reads
# whole rows of n native doubles from stdin and appends each as the CSV line
# ",".join(map(repr, row)), flushing after every chunk; at end of input (the host finished,
# or died: the pipe closes) it writes what it has. It ignores SIGINT (a Ctrl-C is the host's
# to handle; the host closes the pipe when it stops).
_HELPER = """
import signal, sys
from array import array
signal.signal(signal.SIGINT, signal.SIG_IGN)
path, n = sys.argv[1], int(sys.argv[2])
size, pending = 8 * n, b""
read = sys.stdin.buffer.read1
with open(path, "a", newline="", encoding="utf-8") as out:
    while True:
        chunk = read(1 << 20)
        if not chunk:
            break
        pending += chunk
        whole = len(pending) - len(pending) % size
        if whole:
            v = array("d", pending[:whole]).tolist()
            pending = pending[whole:]
            out.write("".join([",".join(map(repr, v[i:i + n])) + "\\n"
                               for i in range(0, len(v), n)]))
            out.flush()
sys.exit(3 if pending else 0)
"""


def _helper_python() -> str | None:
    """The interpreter to start the helper with: this process's, when it is a Python
    executable (a host that embeds Python, a GUI or an FMU importer, may have its own program
    as ``sys.executable``: then no helper, rows are formatted here)."""
    import os
    import sys

    exe = sys.executable
    if exe and os.path.isfile(exe) and os.path.basename(exe).lower().startswith("python"):
        return exe
    return None


class _RowHelper:
    """The helper process that formats rows: raw doubles in, CSV lines appended to ``path``."""

    def __init__(self, path: Path, width: int) -> None:
        import subprocess

        python = _helper_python()
        if python is None:
            raise OSError("no Python interpreter to start the results helper with")
        self.proc = subprocess.Popen(
            [python, "-I", "-S", "-c", _HELPER, str(path), str(width)],
            stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
            start_new_session=True)
        assert self.proc.stdin is not None
        self.stdin = self.proc.stdin
        try:  # Linux: a 1 MiB pipe, so that a busy helper seldom makes the host wait
            import fcntl

            fcntl.fcntl(self.stdin.fileno(), getattr(fcntl, "F_SETPIPE_SZ", 1031), 1 << 20)
        except (ImportError, OSError):
            pass

    def send(self, rows: np.ndarray) -> None:
        """Hand whole rows over (blocks only while the pipe is full)."""
        try:
            self.stdin.write(rows.tobytes())
            self.stdin.flush()
        except (BrokenPipeError, OSError):
            self.close()  # raises with the helper's own message

    def close(self) -> None:
        """End of rows: wait until the helper has written them all."""
        _, err = self.proc.communicate()  # closes stdin: the helper's end of input
        if self.proc.returncode != 0:
            text = err.decode(errors="replace").strip().splitlines()
            raise CosimError(f"the results file's writer process failed (exit code "
                             f"{self.proc.returncode}): {text[-1] if text else 'no message'}")


class CsvWriter:
    """Stream results to a CSV file, whole rows flushed at least every :data:`FLUSH_INTERVAL`.

    Parameters
    ----------
    path : str or Path
        The CSV file; the units go beside it, ``<stem>.units.json``.
    columns : sequence of str, optional
        Output labels to record; all outputs by default.
    every : int
        Record one point in ``every`` (the first and the last are always recorded).
    strings : sequence of str
        Labels of String outputs (values are :data:`~cosim.components.base.STRINGS` codes):
        written as text to ``<stem>.strings.csv`` instead.
    """

    def __init__(self, path: str | Path, columns: Sequence[str] | None = None,
                 every: int = 1, strings: Sequence[str] = ()) -> None:
        if not isinstance(every, int) or every < 1:
            raise ValueError(f"CsvWriter every: expected an integer >= 1, got {every!r}")
        self.path = Path(path)
        self.units_path = self.path.with_name(self.path.stem + ".units.json")
        self._select = _Selection(columns)
        self._every = every
        self._count = 0
        self._file = None
        self._last: tuple[float, np.ndarray] | None = None
        self._string_labels = set(strings)
        self.strings_path = self.path.with_name(self.path.stem + ".strings.csv")
        self._text_file: Any = None
        self._text_writer: Any = None
        self._rows: list[str] = []
        self._text_rows: list[list[str]] = []
        self._flushed = 0.0
        self._numeric = self._text = np.zeros(0, dtype=np.intp)
        self._all_numeric = True
        self._helper: _RowHelper | None = None
        self._block = np.zeros((0, 0))
        self._in_block = 0
        self._formatted = 0  # rows formatted in this process
        self._helper_failed = False
        self._direct = False  # record writes the row into the helper's block itself

    def start(self, labels: Sequence[str], units: Sequence[str], t0: float) -> None:
        """Create the file (and folder), write the header and the units side file."""
        all_cols = self._select.bind(labels)
        is_text = [c in self._string_labels for c in all_cols]
        self._numeric = np.array([i for i, t in enumerate(is_text) if not t], dtype=np.intp)
        self._text = np.array([i for i, t in enumerate(is_text) if t], dtype=np.intp)
        cols = [all_cols[i] for i in self._numeric]
        unit_of = dict(zip(labels, units, strict=True))
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.units_path.write_text(
            json.dumps({"time": "s", **{c: unit_of[c] for c in cols}}, indent=1) + "\n"
        )
        self._file = self.path.open("w", newline="", encoding="utf-8")
        self._file.write(",".join(["time", *cols]) + "\n")
        self._file.flush()
        self._rows, self._text_rows, self._flushed = [], [], time.perf_counter()
        self._all_numeric = self._text.size == 0 and self._select.index is None
        self._helper, self._in_block, self._formatted = None, 0, 0
        self._helper_failed = self._direct = False
        width = 1 + self._numeric.size
        self._block = np.empty((max(1, _BLOCK_BYTES // (8 * width)), width))
        self.strings_path.unlink(missing_ok=True)
        if self._text.size:
            self._text_file = self.strings_path.open("w", newline="", encoding="utf-8")
            self._text_writer = csv.writer(self._text_file)
            self._text_writer.writerow(["time", *(all_cols[i] for i in self._text)])
            self._text_file.flush()

    def _write(self, t: float, values: np.ndarray) -> None:
        assert self._file is not None
        # repr gives the shortest text that reads back to the same double.
        picked = self._select.pick(values)
        if self._helper is not None:  # the helper formats: keep the doubles
            row = self._block[self._in_block]
            row[0] = t
            row[1:] = picked if self._all_numeric else picked[self._numeric]
            self._in_block += 1
        else:
            row_text = [repr(t), *map(repr, picked[self._numeric].tolist())]
            self._rows.append(",".join(row_text) + "\n")
            self._formatted += 1
        if self._text_writer is not None:
            from ..components.base import STRINGS

            self._text_rows.append([repr(t), *(STRINGS.text(c) for c in picked[self._text])])
        if (self._in_block == self._block.shape[0]
                or time.perf_counter() - self._flushed >= FLUSH_INTERVAL
                or (self._helper is None and BACKGROUND and self._formatted >= BACKGROUND_AFTER
                    and not self._helper_failed)):
            self._flush()

    def _flush(self, start_helper: bool = True) -> None:
        """Write the buffered rows (whole rows only) and flush the files."""
        assert self._file is not None
        if self._helper is not None:
            if self._in_block:
                self._helper.send(self._block[: self._in_block])
                self._in_block = 0
        else:
            self._file.write("".join(self._rows))
            self._file.flush()
            self._rows.clear()
            if start_helper and BACKGROUND and self._formatted >= BACKGROUND_AFTER:
                self._start_helper()
        if self._text_writer is not None:
            self._text_writer.writerows(self._text_rows)
            self._text_file.flush()
            self._text_rows.clear()
        self._flushed = time.perf_counter()

    def _start_helper(self) -> None:
        """From now on the helper process formats the rows (appending after those written);
        if it cannot be started, this process goes on formatting them."""
        try:
            self._helper = _RowHelper(self.path, self._block.shape[1])
        except OSError:
            self._helper, self._helper_failed = None, True
        self._direct = (self._helper is not None and self._every == 1 and self._all_numeric
                        and self._text_writer is None)

    def record(self, t: float, values: np.ndarray) -> None:
        """Record one row if it is due (written out within :data:`FLUSH_INTERVAL`)."""
        if self._direct:  # every row, every value a number, the helper formats them:
            i = self._in_block  # _write's path for this case, written out
            block = self._block
            block[i, 0] = t
            block[i, 1:] = values
            self._in_block = i = i + 1
            self._last = None
            self._count += 1
            if i == block.shape[0] or time.perf_counter() - self._flushed >= FLUSH_INTERVAL:
                self._flush()
            return
        if self._count % self._every == 0:
            self._write(t, values)
            self._last = None
        else:
            self._last = (t, values.copy())
        self._count += 1

    def finish(self, result: RunResult) -> None:
        """Write the last point if decimation skipped it, and close the file."""
        if self._file is None:
            return
        if self._last is not None:
            self._write(*self._last)
        self._flush(start_helper=False)
        helper, self._helper = self._helper, None
        self._direct = False
        self._file.close()
        self._file = None
        if helper is not None:
            helper.close()
        if self._text_file is not None:
            self._text_file.close()
            self._text_file = self._text_writer = None


class MemoryRecorder:
    """Keep results in memory (tests, plots); :meth:`arrays` gives one array per label.

    Parameters
    ----------
    columns : sequence of str, optional
        Output labels to keep; all outputs by default.
    """

    def __init__(self, columns: Sequence[str] | None = None) -> None:
        self._select = _Selection(columns)
        self.labels: list[str] = []
        self.units: dict[str, str] = {}
        self._t: list[float] = []
        self._rows: list[np.ndarray] = []
        self.result: RunResult | None = None

    def start(self, labels: Sequence[str], units: Sequence[str], t0: float) -> None:
        """Remember the labels and units."""
        unit_of = dict(zip(labels, units, strict=True))
        self.labels = self._select.bind(labels)
        self.units = {c: unit_of[c] for c in self.labels}
        self._t, self._rows = [], []

    def record(self, t: float, values: np.ndarray) -> None:
        """Store one point."""
        self._t.append(t)
        self._rows.append(np.array(self._select.pick(values), dtype=float))

    def finish(self, result: RunResult) -> None:
        """Keep the run result."""
        self.result = result

    @property
    def time(self) -> np.ndarray:
        """Recorded times [s]."""
        return np.array(self._t)

    def arrays(self) -> dict[str, np.ndarray]:
        """``{"time": t, label: values, ...}``."""
        data = np.array(self._rows).reshape(len(self._rows), len(self.labels))
        return columns.Columns({"time": self.time,
                                **{c: data[:, i] for i, c in enumerate(self.labels)}})

    def __getitem__(self, label: str) -> np.ndarray:
        if label == "time":
            return self.time
        found = columns.find(label, self.labels)
        if found is None:
            raise KeyError(f"no recorded output '{label}' (recorded: {', '.join(self.labels)})")
        k = self.labels.index(found)
        return np.array([row[k] for row in self._rows])


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a results CSV written by :class:`CsvWriter` (complete rows only).

    A final line without its newline (a process killed while writing it) is ignored.

    Parameters
    ----------
    path : str or Path
        The ``results.csv`` file.
    """
    text = Path(path).read_text(encoding="utf-8")
    lines = text.split("\n")
    header = lines[0].split(",")
    complete = lines[1:-1]  # after the last newline: "" or a row cut off mid-write
    rows = [ln.split(",") for ln in complete if ln]
    data = np.array([[float(v) for v in r] for r in rows if len(r) == len(header)]).reshape(
        -1, len(header)
    )
    out = columns.Columns({h: data[:, i] for i, h in enumerate(header)})
    if any(not math.isfinite(v) for v in out.get("time", np.array([]))):
        raise ValueError(f"{path}: non-finite time in results")
    return out


class ProgressBar:
    """A rich progress bar: simulated time, vehicle speed, simulated s per wall s.

    Redrawn at most ten times a second so that it costs nothing per macro step.
    """

    def __init__(self, t_stop: float, enabled: bool = True) -> None:
        self.t_stop, self.enabled = t_stop, enabled
        self._progress: Any = None
        self._speed_index: int | None = None
        self._last_draw = 0.0
        self._t0_wall = 0.0
        self._t0 = 0.0

    def start(self, labels: Sequence[str], units: Sequence[str], t0: float) -> None:
        """Open the bar."""
        speed = columns.find_preferring("vehicle", "speed", labels)
        self._speed_index = None if speed is None else list(labels).index(speed)
        self._t0, self._t0_wall = t0, time.perf_counter()
        if not self.enabled:
            return
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        self._progress = Progress(
            TextColumn("[bold]t = {task.fields[t]:8.3f} / {task.total:.3f} s"),
            BarColumn(),
            TextColumn("v = {task.fields[v]} m/s"),
            TextColumn("{task.fields[rate]} sim s/s"),
            TimeElapsedColumn(),
            transient=False,
        )
        self._progress.start()
        self._task = self._progress.add_task("run", total=self.t_stop, t=t0, v="-", rate="-")

    def record(self, t: float, values: np.ndarray) -> None:
        """Redraw if 0.1 s of wall time has passed."""
        if self._progress is None:
            return
        now = time.perf_counter()
        if now - self._last_draw < 0.1 and t < self.t_stop:
            return
        self._last_draw = now
        v = "-" if self._speed_index is None else f"{values[self._speed_index]:6.3f}"
        rate = (t - self._t0) / max(now - self._t0_wall, 1e-9)
        self._progress.update(self._task, completed=t, t=t, v=v, rate=f"{rate:.3g}")

    def finish(self, result: RunResult) -> None:
        """Close the bar."""
        if self._progress is not None:
            self._progress.stop()
            self._progress = None


class LastValues:
    """Keeps the last recorded values (the final state) and when the steps happened."""

    def __init__(self) -> None:
        self.labels: list[str] = []
        self.t: float | None = None
        self.values: np.ndarray | None = None
        self.count = 0
        self.wall: list[float] = []  # at the start point, after step 1, after the last step
        self.times: list[float] = []

    def start(self, labels: Sequence[str], units: Sequence[str], t0: float) -> None:
        """Remember the labels."""
        self.labels = list(labels)

    def record(self, t: float, values: np.ndarray) -> None:
        """Keep this point."""
        self.t, self.values = t, values.copy()
        now = time.perf_counter()
        wall = self.wall
        if len(wall) == 3:  # the last step's entry, replaced in place
            wall[2], self.times[2] = now, t
        else:
            wall.append(now)
            self.times.append(t)
        self.count += 1

    def first_step_wall_time(self) -> float:
        """Wall time of the first macro step [s] (0 if none was taken)."""
        return self.wall[1] - self.wall[0] if len(self.wall) > 1 else 0.0

    def steady_rate(self) -> float:
        """Simulated s per wall s after the first step (the whole rate if only one step)."""
        if len(self.wall) > 2 and self.wall[2] > self.wall[1]:
            return (self.times[2] - self.times[1]) / (self.wall[2] - self.wall[1])
        if len(self.wall) == 2 and self.wall[1] > self.wall[0]:
            return (self.times[1] - self.times[0]) / (self.wall[1] - self.wall[0])
        return 0.0

    def finish(self, result: RunResult) -> None:
        """Nothing to close."""

    def as_dict(self) -> dict[str, float]:
        """``{"time": t, label: value, ...}`` (bare port names answer when unique); empty
        before the first point."""
        if self.values is None or self.t is None:
            return columns.Columns()
        return columns.Columns({"time": float(self.t), **{
            k: float(v) for k, v in zip(self.labels, self.values, strict=True)}})
