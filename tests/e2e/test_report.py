"""Report: the FFT amplitude scaling, results reading, key metrics."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cosim.errors import CosimError
from cosim.report import Results, amplitude_spectrum, key_metrics, plot_fft, read_results

H = 1.0e-3  # s, sample period as the default macro step


def _sine(amplitude: float, frequency: float, duration: float = 2.0, offset: float = 9.81):
    t = np.arange(round(duration / H) + 1) * H
    return t, offset + amplitude * np.sin(2 * np.pi * frequency * t + 0.3)


@pytest.mark.parametrize("window", ["hann", "rectangular"])
def test_a_bin_centred_sine_reads_its_amplitude(window):
    # 2001 samples over 2 s: bins every 1/2.001 Hz; put the sine exactly on bin 25.
    t, x = _sine(0.7, 25 / (2001 * H))
    spec = amplitude_spectrum(t, x, window)
    k = int(np.argmax(spec.amplitude))
    assert k == 25
    assert spec.amplitude[k] == pytest.approx(0.7, rel=1e-3)
    assert spec.amplitude[0] < 1e-3  # the 9.81 offset (gravity) is removed


def test_hann_off_bin_loss_is_bounded_by_its_scalloping_loss():
    # Half a bin off centre the Hann window reads 1.42 dB (15.3 %) low at most.
    t, x = _sine(1.0, 25.5 / (2001 * H))
    peak = np.max(amplitude_spectrum(t, x, "hann").amplitude)
    assert 0.84 < peak <= 1.0


def test_two_tones_and_the_window_span():
    t, x = _sine(2.0, 10.0)
    x += 0.05 * np.sin(2 * np.pi * 60.0 * t)
    spec = amplitude_spectrum(t, x, "hann", t_start=0.5, t_end=1.5)
    f = spec.frequency
    assert f[1] == pytest.approx(1.0 / (1001 * H))
    at = {hz: spec.amplitude[np.argmin(np.abs(f - hz))] for hz in (10.0, 60.0)}
    assert at[10.0] == pytest.approx(2.0, rel=0.16)
    assert at[60.0] == pytest.approx(0.05, rel=0.16)
    between = spec.amplitude[(f > 25) & (f < 45)]
    assert np.max(between) < 1e-3


def test_uneven_samples_are_resampled_onto_the_finest_step():
    t, _ = _sine(1.0, 20.0)
    rng = np.random.default_rng(1)
    t_uneven = np.sort(np.concatenate([t[::2], t[1::2][rng.random(t[1::2].size) < 0.5]]))
    x = np.sin(2 * np.pi * 20.0 * t_uneven)
    spec = amplitude_spectrum(t_uneven, x, "hann")
    assert spec.sample_period == pytest.approx(H)
    assert np.max(spec.amplitude) == pytest.approx(1.0, rel=0.16)


def test_too_short_a_span_is_an_error():
    t, x = _sine(1.0, 10.0)
    with pytest.raises(CosimError, match="need at least 8"):
        amplitude_spectrum(t, x, t_start=1.999)


def test_fft_plot_and_csv(tmp_path):
    t, x = _sine(0.5, 20.0)
    results = Results({"time": t, "vertical_acceleration": x},
                      {"vertical_acceleration": "m/s2"})
    png, csv = plot_fft(results, tmp_path)
    assert png.read_bytes()[:4] == b"\x89PNG"
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data[0, 0] == 0.0 and data[-1, 0] <= 100.0
    assert csv.read_text().splitlines()[0] == "frequency_Hz,amplitude_m/s2"


def test_read_results_stops_at_a_row_cut_by_a_kill(tmp_path):
    path = tmp_path / "results.csv"
    path.write_text("time,speed\n0.0,1.0\n0.001,1.5\n0.002,1.")
    (tmp_path / "results.units.json").write_text(json.dumps({"time": "s", "speed": "m/s"}))
    r = read_results(path)
    assert r.time.tolist() == [0.0, 0.001]
    assert r["speed"].tolist() == [1.0, 1.5]
    assert r.units["speed"] == "m/s"


@pytest.mark.parametrize("body, kept", [
    ("0,1,2\n1,2\n2,3,4\n", [0.0]),        # a short row ends the readable part
    ("0,1,2\n1,x,3\n2,3,4\n", [0.0]),      # so does a field that is not a number
    ("0,1\n1,2\n2,3\n", []),              # every row short: none is a result, even when
])                                         # the values would fill whole rows of the header
def test_read_results_stops_at_a_short_or_unreadable_row(tmp_path, body, kept):
    path = tmp_path / "r.csv"
    path.write_text("time,a,b\n" + body)
    r = read_results(path)
    assert r.time.tolist() == kept and r["b"].size == len(kept)


def test_read_results_with_a_units_row(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("time,speed\ns,m/s\n0.0,1.0\n")
    r = read_results(path)
    assert r.units == {"time": "s", "speed": "m/s"} and r.time.tolist() == [0.0]


def test_read_results_refuses_a_file_without_time(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(CosimError, match="'time'"):
        read_results(path)


def test_metrics_of_a_known_motion():
    t = np.linspace(0.0, 2.0, 2001)
    v = 1.0 + t  # m/s, uniform acceleration
    x = t + 0.5 * t**2
    a = 0.2 * np.sin(2 * np.pi * 5 * t)
    r = Results({"time": t, "speed": v, "x": x, "y": 0 * t, "pitch": -0.1 * t,
                 "vertical_acceleration": 9.81 + a, "slip_left": 0 * t + 0.1,
                 "slip_right": 0 * t + 0.3}, {})
    m = key_metrics(r)
    assert m["max_speed"] == 3.0
    assert m["mean_speed"] == pytest.approx(2.0, rel=1e-9)
    assert m["distance"] == pytest.approx(4.0, rel=1e-9)
    assert m["max_abs_pitch"] == pytest.approx(0.2)
    assert m["rms_vertical_acceleration"] == pytest.approx(0.2 / np.sqrt(2), rel=1e-3)
    assert m["mean_slip"] == pytest.approx(0.2)
    assert m["mean_sinkage"] is None


def test_key_metrics_read_the_vehicle_when_another_component_has_a_speed():
    """Regression: a second `speed` output renamed the vehicle's column and the metrics went
    None. Columns are always qualified and the metrics read the vehicle's."""

    t = np.linspace(0.0, 1.0, 11)
    results = Results(columns={"time": t, "vehicle.speed": 2.0 + 0.0 * t,
                               "trailer.speed": 9.0 + 0.0 * t,
                               "vehicle.pitch": 0.01 * t}, units={})
    m = key_metrics(results)
    assert m["max_speed"] == 2.0 and m["distance"] == pytest.approx(2.0)
    assert m["max_abs_pitch"] == pytest.approx(0.01)
    # A system without the vehicle: the one `speed` there is.
    alone = Results(columns={"time": t, "cart.speed": 3.0 + 0.0 * t}, units={})
    assert key_metrics(alone)["max_speed"] == 3.0
    # Two carts and no vehicle: which speed is meant is unknown, so none is reported.
    two = Results(columns={**alone.columns, "wagon.speed": 4.0 + 0.0 * t}, units={})
    assert key_metrics(two)["max_speed"] is None
