"""Fig. 8 over the shipped ditch scenarios (issue 15 item 3): the band comparison and its
must-show."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.paper import load_cases
from cosim.paper.ditch_bands import compare_bands, ditch_bands, format_band_table

CASE = load_cases()["ditch_bands"]


def _record(scale: float, f_hz: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(4000) * 1e-3
    return t, scale * sum(np.sin(2 * np.pi * f * t) for f in f_hz)


def test_equal_records_meet_it_and_a_factor_three_band_does_not():
    """Same signal: every ratio 1 and met; the super-element 3x louder in one band below
    20 Hz only: that band is out and the verdict fails (as does the peak)."""
    f = (3.0, 12.0, 40.0)
    same = compare_bands({"detailed": _record(1.0, f), "superelement": _record(1.0, f)}, 0.5,
                         CASE)
    assert same.summary["must_show_met"]
    assert np.allclose([r[3] for r in same.tables[0].rows], 1.0)
    t, a = _record(1.0, f)
    louder = a + 2.0 * np.sin(2 * np.pi * 12.0 * t)
    worse = compare_bands({"detailed": (t, a), "superelement": (t, louder)}, 0.5, CASE)
    assert not worse.summary["must_show_met"]
    assert worse.summary["worst_band_up_to_split"]["centre_Hz"] == pytest.approx(12.589, 1e-3)
    assert worse.summary["worst_band_up_to_split"]["ratio"] == pytest.approx(3.0, rel=0.05)
    assert "OUT" in format_band_table(worse)


@pytest.mark.slow
def test_shipped_ditch_scenarios_meet_the_must_show(tmp_path):
    """Both shipped ditch scenarios run as the user runs them (~20 min of the detailed
    model on a loaded 2-core machine): every 1/3-octave band up to 20 Hz of the
    super-element within a factor 2 of the detailed model, its peak |a| at most 1.5x."""
    res = ditch_bands(tmp_path)
    s = res.summary
    assert s["must_show_met"], s
