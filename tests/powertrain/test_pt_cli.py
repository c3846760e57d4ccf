"""``cosim list powertrains`` prints every registered power train with its ports and units."""

from __future__ import annotations

from cosim.cli import main


def test_list_powertrains(capsys, monkeypatch) -> None:
    monkeypatch.setenv("COLUMNS", "200")  # the console is made at each print: it sees this
    assert main(["list", "powertrains"]) == 0
    out = capsys.readouterr().out
    for name in ("paper", "m113", "electric"):
        assert name in out
    assert "speed [m/s]" in out and "sprocket_torque_left [N.m]" in out
    assert "fuel_rate [kg/s]" in out and "lockup [1]" in out
