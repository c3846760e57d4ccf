"""Pictures and key numbers from a ``results.csv``: time histories and the FFT of paper Fig. 8.

Reads what the master's CSV writer streams: a header of port names (``time`` first), an
optional second row of units, then one row per recorded macro step. A file cut short by an
interrupted run is read up to its last complete row.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import columns
from .errors import CosimError


@dataclass(frozen=True)
class Results:
    """Recorded signals of one run.

    Parameters
    ----------
    columns : dict of str to ndarray
        ``time`` [s] and every recorded port by its name, SI units.
    units : dict of str to str
        Unit per column where the file states it.
    """

    columns: dict[str, np.ndarray]
    units: dict[str, str]

    @property
    def time(self) -> np.ndarray:
        """Sample times [s]."""
        return self.columns["time"]

    def column(self, name: str) -> str | None:
        """The column ``name`` means (``component.port``, or a bare port name recorded by one
        component only); None when not recorded. Raises CosimError for an ambiguous name."""
        return columns.find(name, self.columns)

    def has(self, *names: str) -> bool:
        """True when every name is a recorded column (see :meth:`column`)."""
        return all(self.column(n) is not None for n in names)

    def __getitem__(self, name: str) -> np.ndarray:
        found = self.column(name)
        if found is None:
            raise KeyError(f"'{name}' is not recorded (columns: {', '.join(self.columns)})")
        return self.columns[found]


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_results(path: str | Path) -> Results:
    """Read a results file, stopping at the first incomplete or unreadable row.

    A last line without its newline is a row cut by a killed process and is dropped.

    Parameters
    ----------
    path : str or Path
        ``results.csv``; units come from its second row when that row is not numeric, else
        from ``results.units.json`` beside it when present.

    Raises
    ------
    CosimError
        If the file is missing, empty or has no ``time`` column.
    """
    path = Path(path)
    if not path.is_file():
        raise CosimError(f"{path}: results file not found")
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines()
    if lines and not text.endswith("\n"):
        # The writer ends every row with a newline: a last line without one was cut mid-write
        # (and may even parse, "1.2" cut from "1.25"), so it is not a result.
        lines = lines[:-1]
    rows = list(csv.reader(lines))
    if not rows or "time" not in rows[0]:
        raise CosimError(f"{path}: no header with a 'time' column")
    header = [h.strip() for h in rows[0]]
    body = rows[1:]
    units: dict[str, str] = {}
    if body and not all(_is_number(v) for v in body[0]):
        units = dict(zip(header, (u.strip() for u in body[0]), strict=False))
        body = body[1:]
    side = path.with_name(path.stem + ".units.json")
    if not units and side.is_file():
        units = {str(k): str(v) for k, v in json.loads(side.read_text()).items()}
    width = len(header)
    try:  # the common case, every row whole and numeric: parsed in one call
        data = np.array(body, dtype=float)
    except ValueError:
        data = None
    if data is not None and data.shape == (len(body), width):
        return Results({name: data[:, i] for i, name in enumerate(header)}, units)
    values = []
    for row in body:
        if len(row) != width:
            break  # a row cut by an interruption ends the readable part
        try:
            values.append([float(v) for v in row])
        except ValueError:
            break  # so does a row with a field that is not a number
    data = np.array(values, dtype=float).reshape(-1, len(header))
    return Results({name: data[:, i] for i, name in enumerate(header)}, units)


@dataclass(frozen=True)
class Spectrum:
    """Single-sided amplitude spectrum.

    Parameters
    ----------
    frequency : ndarray
        Bin frequencies [Hz].
    amplitude : ndarray
        Amplitude of a sinusoid at that frequency, signal units (a sine of amplitude A
        centred on a bin reads A).
    window : str
        Window applied.
    sample_period : float
        Uniform sample period used [s].
    """

    frequency: np.ndarray
    amplitude: np.ndarray
    window: str
    sample_period: float


def amplitude_spectrum(
    time: np.ndarray, signal: np.ndarray, window: str = "hann", t_start: float = 0.0,
    t_end: float | None = None,
) -> Spectrum:
    """Amplitude spectrum of a sampled signal over a time window.

    The mean is removed (the gravity offset would otherwise fill the low bins with window
    leakage), the window applied, and the one-sided FFT scaled by ``2 / sum(w)`` (coherent
    gain of the window corrected), so a sinusoid of amplitude A centred on a bin reads A; the
    DC bin is scaled by ``1 / sum(w)``. Non-uniform samples (adaptive macro steps) are first
    interpolated linearly onto a uniform grid at the smallest sample period.

    Parameters
    ----------
    time : ndarray
        Sample times [s], increasing.
    signal : ndarray
        Samples, any unit.
    window : {'hann', 'rectangular'}
        Window function.
    t_start, t_end : float
        Analysed span [s]; ``t_end`` None = to the last sample.

    Raises
    ------
    CosimError
        If fewer than 8 samples fall in the span.
    """
    time = np.asarray(time, dtype=float)
    signal = np.asarray(signal, dtype=float)
    end = time[-1] if t_end is None else t_end
    keep = (time >= t_start - 1e-12) & (time <= end + 1e-12) & np.isfinite(signal)
    t, x = time[keep], signal[keep]
    if t.size < 8:
        raise CosimError(
            f"FFT: only {t.size} samples between {t_start} s and {end} s; need at least 8"
        )
    steps = np.diff(t)
    h = float(np.min(steps))
    if np.max(steps) - h > 1e-9 * max(h, 1e-300) + 1e-12:
        grid = t[0] + h * np.arange(math.floor((t[-1] - t[0]) / h + 1e-9) + 1)
        x = np.interp(grid, t, x)
    x = x - np.mean(x)
    n = x.size
    if window == "hann":
        w = np.hanning(n)
    elif window == "rectangular":
        w = np.ones(n)
    else:
        raise CosimError(f"FFT: unknown window '{window}'; use 'hann' or 'rectangular'")
    spectrum = np.fft.rfft(x * w)
    amplitude = np.abs(spectrum) * (2.0 / np.sum(w))
    amplitude[0] *= 0.5
    if n % 2 == 0:
        amplitude[-1] *= 0.5  # the Nyquist bin has no mirror either
    return Spectrum(np.fft.rfftfreq(n, h), amplitude, window, h)


# Which columns each time-history plot draws: (title, y label, [(column, legend, scale)]).
_PLOTS: dict[str, tuple[str, str, list[tuple[str, str, float]]]] = {
    "speed": ("Forward speed", "speed [m/s]", [
        ("speed", "vehicle", 1.0), ("speed_ref", "reference", 1.0)]),
    "gear": ("Gear", "gear [-]", [("gear", "gear", 1.0)]),
    "torques": ("Sprocket and brake torques", "torque [kN·m]", [
        ("sprocket_torque_left", "sprocket left", 1e-3),
        ("sprocket_torque_right", "sprocket right", 1e-3),
        ("brake_torque_left", "brake left", 1e-3),
        ("brake_torque_right", "brake right", 1e-3)]),
    "pitch": ("Chassis pitch (positive nose down)", "pitch [deg]", [
        ("pitch", "pitch", 180.0 / math.pi)]),
    "vertical_acceleration": ("Mass-centre vertical acceleration", "acceleration [m/s²]", [
        ("vertical_acceleration", "world z", 1.0)]),
}


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_time_histories(results: Results, which: list[str], out_dir: str | Path) -> list[Path]:
    """One PNG per requested plot whose columns were recorded.

    Parameters
    ----------
    results : Results
        Recorded signals.
    which : list of str
        Plot names among ``speed``, ``gear``, ``torques``, ``pitch``,
        ``vertical_acceleration``.
    out_dir : str or Path
        Folder the PNGs are written to (``<name>.png``).

    Returns
    -------
    list of Path
        Files written; a plot with none of its columns recorded is skipped. A column is the
        vehicle's (``vehicle.pitch``), else the one column of that port name.
    """
    plt = _figure()
    out_dir = Path(out_dir)
    written = []
    for name in which:
        title, ylabel, lines = _PLOTS[name]
        found = [(columns.find_preferring("vehicle", c, results.columns), label, s)
                 for c, label, s in lines]
        present = [(c, label, s) for c, label, s in found if c is not None]
        if not present or results.time.size == 0:
            continue
        fig, ax = plt.subplots(figsize=(8, 4))
        for column, label, scale in present:
            ax.plot(results.time, results.columns[column] * scale, label=label, lw=1.0)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(True, alpha=0.4)
        if len(present) > 1:
            ax.legend()
        path = out_dir / f"{name}.png"
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    return written


def plot_fft(
    results: Results, out_dir: str | Path, signal: str = "vertical_acceleration",
    band: tuple[float, float] = (0.0, 100.0), amplitude_range: tuple[float, float] = (0.01, 10.0),
    window: str = "hann", t_start: float = 0.0, t_end: float | None = None,
) -> tuple[Path, Path]:
    """Paper Fig. 8: amplitude spectrum of a signal on a log axis; PNG and CSV.

    Parameters
    ----------
    results : Results
        Recorded signals; ``signal`` must be among them.
    out_dir : str or Path
        Folder for ``fft_<signal>.png`` and ``fft_<signal>.csv``.
    signal : str
        Column analysed (paper: mass-centre vertical acceleration [m/s²]).
    band : (float, float)
        Frequency axis [Hz].
    amplitude_range : (float, float)
        Log amplitude axis, signal units.
    window : str
        ``'hann'`` or ``'rectangular'``.
    t_start, t_end : float
        Analysed span [s].
    """
    if not results.has(signal):
        raise CosimError(f"FFT: '{signal}' was not recorded in results.csv")
    spec = amplitude_spectrum(results.time, results[signal], window, t_start, t_end)
    out_dir = Path(out_dir)
    in_band = (spec.frequency >= band[0]) & (spec.frequency <= band[1])
    csv_path = out_dir / f"fft_{signal}.csv"
    unit = results.units.get(signal, "")
    np.savetxt(
        csv_path, np.column_stack([spec.frequency[in_band], spec.amplitude[in_band]]),
        delimiter=",", header=f"frequency_Hz,amplitude_{unit or 'signal_units'}", comments="",
    )
    plt = _figure()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.semilogy(spec.frequency[in_band], np.maximum(spec.amplitude[in_band], 1e-300), lw=1.0)
    ax.set_xlim(*band)
    ax.set_ylim(*amplitude_range)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"amplitude [{unit or 'signal units'}]")
    span = f"{spec_span(results.time, t_start, t_end)}"
    ax.set_title(
        f"Amplitude spectrum of {signal}, {span}\n{window} window, single-sided, scaled "
        f"2/Σw (a sine of amplitude A reads A); Δf = {spec.frequency[1]:.3g} Hz",
        fontsize=9,
    )
    ax.grid(True, which="both", alpha=0.4)
    png_path = out_dir / f"fft_{signal}.png"
    fig.tight_layout()
    fig.savefig(png_path, dpi=120)
    plt.close(fig)
    return png_path, csv_path


def spec_span(time: np.ndarray, t_start: float, t_end: float | None) -> str:
    """Human-readable analysed span."""
    end = float(time[-1]) if t_end is None else t_end
    return f"t = {max(t_start, float(time[0])):.3g}–{end:.3g} s"


def _integral(y: np.ndarray, t: np.ndarray) -> float:
    """Trapezoidal integral (numpy 1.26 has no ``trapezoid``, 2.x no ``trapz``)."""
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def _mean_of(results: Results, *names: str) -> float | None:
    present = [results.columns[n] for n in names if n is not None]
    if not present or results.time.size == 0:
        return None
    return float(np.mean(np.concatenate(present)))


def plot_outputs(results: Results, out_dir: str | Path, most: int = 12) -> list[Path]:
    """``outputs.png``: the first ``most`` recorded signals over time, one panel each.

    For a system without the vehicle, whose signals the named plots do not know.
    """
    names = [n for n in results.columns if n != "time"][:most]
    if not names or results.time.size == 0:
        return []
    plt = _figure()
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 1.6 * len(names) + 0.6), sharex=True,
                             squeeze=False)
    for ax, name in zip(axes[:, 0], names, strict=True):
        unit = results.units.get(name, "")
        ax.plot(results.time, results[name], lw=1.0)
        ax.set_ylabel(f"{name}\n[{unit}]" if unit else name, fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    path = Path(out_dir) / "outputs.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return [path]


def key_metrics(results: Results, vehicle: str = "vehicle") -> dict[str, float | None]:
    """Numbers a mobility engineer looks at first (SI units).

    Each is read from the ``vehicle`` component's column (``vehicle.speed``), or from the one
    column of that port name in a system without that component. None means the port was not
    recorded (``outputs.ports`` left it out, or no component has it), or several components
    other than ``vehicle`` record it, so which one is meant is unknown.

    ``distance`` is the path length of the mass centre in the ground plane from ``x``, ``y``
    (or the time integral of ``speed`` when the position was not recorded);
    ``rms_vertical_acceleration`` is about the mean (gravity and steady offsets removed).
    """
    t = results.time
    metrics: dict[str, float | None] = {
        "max_speed": None, "mean_speed": None, "distance": None, "max_abs_pitch": None,
        "rms_vertical_acceleration": None, "mean_slip": None, "mean_sinkage": None,
    }
    if t.size == 0:
        return metrics
    col = {port: columns.find_preferring(vehicle, port, results.columns)
           for port in ("speed", "x", "y", "pitch", "vertical_acceleration", "slip_left",
                        "slip_right", "sinkage_left", "sinkage_right")}
    speed = None if col["speed"] is None else results.columns[col["speed"]]
    if speed is not None:
        metrics["max_speed"] = float(np.max(speed))
        metrics["mean_speed"] = (_integral(speed, t) / float(t[-1] - t[0])
                                 if t.size > 1 else float(speed[0]))
    if col["x"] is not None and col["y"] is not None:
        x, y = results.columns[col["x"]], results.columns[col["y"]]
        metrics["distance"] = float(np.sum(np.hypot(np.diff(x), np.diff(y))))
    elif speed is not None:
        metrics["distance"] = _integral(speed, t)
    if col["pitch"] is not None:
        metrics["max_abs_pitch"] = float(np.max(np.abs(results.columns[col["pitch"]])))
    if col["vertical_acceleration"] is not None:
        a = results.columns[col["vertical_acceleration"]]
        metrics["rms_vertical_acceleration"] = float(np.sqrt(np.mean((a - np.mean(a)) ** 2)))
    metrics["mean_slip"] = _mean_of(results, col["slip_left"], col["slip_right"])
    metrics["mean_sinkage"] = _mean_of(results, col["sinkage_left"], col["sinkage_right"])
    return metrics
    if results.has("speed"):
        metrics["max_speed"] = float(np.max(results["speed"]))
        metrics["mean_speed"] = (
            _integral(results["speed"], t) / float(t[-1] - t[0])
            if t.size > 1 else float(results["speed"][0])
        )
    if results.has("x", "y"):
        metrics["distance"] = float(np.sum(np.hypot(np.diff(results["x"]), np.diff(results["y"]))))
    elif results.has("speed"):
        metrics["distance"] = _integral(results["speed"], t)
    if results.has("pitch"):
        metrics["max_abs_pitch"] = float(np.max(np.abs(results["pitch"])))
    if results.has("vertical_acceleration"):
        a = results["vertical_acceleration"]
        metrics["rms_vertical_acceleration"] = float(np.sqrt(np.mean((a - np.mean(a)) ** 2)))
    metrics["mean_slip"] = _mean_of(results, "slip_left", "slip_right")
    metrics["mean_sinkage"] = _mean_of(results, "sinkage_left", "sinkage_right")
    return metrics
